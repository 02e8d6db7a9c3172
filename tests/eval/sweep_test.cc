// Sweep expansion: counts, names, seeds independent of shard and order, named levels,
// random draws, strict errors, shard selection from flags and the environment.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>

#include "core/error.h"
#include "eval/sweep.h"

namespace stepover::eval {
namespace {
namespace fs = std::filesystem;

std::string TmpDir(const std::string& name) {
  const char* t = std::getenv("STEPOVER_TEST_TMP");
  fs::path p = fs::path(t ? t : "/tmp") / ("sweep_test_" + name);
  fs::create_directories(p);
  return p.string();
}

std::string WriteSweep(const std::string& name, const std::string& text) {
  const std::string path = TmpDir(name) + "/sweep.json";
  std::ofstream(path) << text;
  return path;
}

const std::string kBase = std::string("\"") + STEPOVER_SOURCE_DIR + "/scenes/paper_box.json\"";

TEST(Sweep, DefaultSweepHas216ScenesWithUniqueNamesAndSeeds) {
  const Sweep s = LoadSweep(std::string(STEPOVER_SOURCE_DIR) + "/scenes/sweeps/default.json");
  EXPECT_EQ(s.name, "default");
  ASSERT_EQ(s.grid.size(), 3u);
  EXPECT_EQ(s.grid[0].name, "lighting");
  EXPECT_GE(s.grid[0].levels.size(), 5u);
  EXPECT_GE(s.grid[1].levels.size(), 5u);
  EXPECT_EQ(s.NumScenes(), 216);
  const auto items = ExpandSweep(s);
  std::set<std::string> names;
  std::set<uint64_t> seeds;
  for (const auto& it : items) {
    names.insert(it.name);
    seeds.insert(it.seed);
    EXPECT_EQ(it.scene_json["render"]["spp"], 1);  // the sweep's `set`
    EXPECT_EQ(it.scene_json["camera"]["width"], 640);
    BuildScene(s, it);  // every scene parses
  }
  EXPECT_EQ(names.size(), 216u);
  EXPECT_EQ(seeds.size(), 216u);
  EXPECT_EQ(items[0].name, "default_000");
  EXPECT_EQ(items[215].name, "default_215");
}

TEST(Sweep, LastFactorVariesFastestAndNamedLevelsSetSeveralKeys) {
  const std::string path = WriteSweep("order", R"({"name": "ord", "base": )" + kBase + R"(,
    "grid": {"lighting": [{"name": "dim", "set": {"lights.sun.irradiance": 0.5, "lights.ambient.radiance": 0.05}},
                          {"name": "bright", "set": {"lights.sun.irradiance": 6.0, "lights.ambient.radiance": 0.5}}],
             "sensor.noise.read_sigma": [0, 2, 4]}})");
  const Sweep s = LoadSweep(path);
  ASSERT_EQ(s.NumScenes(), 6);
  const SweepItem a = ExpandItem(s, 4);  // lighting 1 (bright), noise 1 (2)
  EXPECT_EQ(a.name, "ord_4");
  EXPECT_EQ(a.factors[0].second, "bright");
  EXPECT_EQ(a.factors[1].second, 2);
  EXPECT_DOUBLE_EQ(a.scene_json["lights"]["sun"]["irradiance"].get<double>(), 6.0);
  EXPECT_DOUBLE_EQ(a.scene_json["lights"]["ambient"]["radiance"].get<double>(), 0.5);
  EXPECT_EQ(a.scene_json["sensor"]["noise"]["read_sigma"], 2);
  EXPECT_EQ(a.scene_json["name"], "ord_4");
  const render::Scene scene = BuildScene(s, a);
  EXPECT_DOUBLE_EQ(scene.sun.irradiance, 6.0);
  EXPECT_DOUBLE_EQ(scene.sensor.read_sigma, 2.0);
  EXPECT_EQ(scene.seed, a.seed);
  EXPECT_EQ(a.seed, SceneSeed("ord", 4, -1));
}

TEST(Sweep, ShardsPartitionTheScenesAndRenderTheSame) {
  const std::string path = WriteSweep("shard", R"({"name": "sh", "base": )" + kBase + R"(,
    "grid": {"boxes[0].yaw": [0, 10, 20, 30, 40]},
    "random": {"count": 3, "ranges": {"boxes[0].position[1]": [-0.05, 0.05], "render.spp": [1, 4]}}})");
  const Sweep s = LoadSweep(path);
  ASSERT_EQ(s.NumScenes(), 15);
  const auto all = ExpandSweep(s);
  EXPECT_EQ(all[7].name, "sh_2_r1");
  for (int n : {1, 2, 4, 7, 20}) {
    std::vector<int> seen(15, 0);
    for (int k = 0; k < n; ++k)
      for (int i : ShardIndices(15, k, n)) {
        ++seen[i];
        const SweepItem it = ExpandItem(s, i);  // produced alone, in any order
        EXPECT_EQ(it.name, all[i].name);
        EXPECT_EQ(it.seed, all[i].seed);
        EXPECT_EQ(it.scene_json, all[i].scene_json);
      }
    for (int c : seen) EXPECT_EQ(c, 1) << "n = " << n;
  }
  // Random draws: in range, integers where the range is, different across draws.
  std::set<double> ys;
  for (const auto& it : all) {
    const double y = it.scene_json["boxes"][0]["position"][1].get<double>();
    EXPECT_GE(y, -0.05);
    EXPECT_LT(y, 0.05);
    ys.insert(y);
    ASSERT_TRUE(it.scene_json["render"]["spp"].is_number_integer());
    EXPECT_GE(it.scene_json["render"]["spp"].get<int>(), 1);
    EXPECT_LE(it.scene_json["render"]["spp"].get<int>(), 4);
  }
  EXPECT_EQ(ys.size(), 15u);
  // A renamed sweep draws differently (seeds derive from the name).
  const std::string path2 = WriteSweep("shard2", R"({"name": "sh2", "base": )" + kBase + R"(,
    "grid": {"boxes[0].yaw": [0, 10, 20, 30, 40]},
    "random": {"count": 3, "ranges": {"boxes[0].position[1]": [-0.05, 0.05]}}})");
  EXPECT_NE(ExpandItem(LoadSweep(path2), 0).seed, all[0].seed);
}

void ExpectInputError(const std::string& name, const std::string& text, const std::string& key_part) {
  const std::string path = WriteSweep(name, text);
  try {
    LoadSweep(path);
    Sweep s = LoadSweep(path);
    for (int i = 0; i < s.NumScenes(); ++i) BuildScene(s, ExpandItem(s, i));
    FAIL() << name << ": no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(key_part), std::string::npos) << name << ": " << e.what();
    EXPECT_NE(std::string(e.what()).find("sweep.json"), std::string::npos) << e.what();
  }
}

TEST(Sweep, BadSweepsNameFileAndKey) {
  ExpectInputError("unknown", R"({"name": "x", "base": )" + kBase + R"(, "grids": {}})", "grids");
  ExpectInputError("noname", R"({"base": )" + kBase + R"(})", "name");
  ExpectInputError("badname", R"({"name": "a b", "base": )" + kBase + R"(})", "name");
  ExpectInputError("nobase", R"({"name": "x", "base": "missing.json"})", "base");
  ExpectInputError("empty", R"({"name": "x", "base": )" + kBase + R"(, "grid": {"boxes[0].yaw": []}})", "grid.boxes[0].yaw");
  ExpectInputError("index", R"({"name": "x", "base": )" + kBase + R"(, "grid": {"boxes[3].yaw": [1]}})", "boxes[3].yaw");
  ExpectInputError("mixed", R"({"name": "x", "base": )" + kBase +
                                R"(, "grid": {"l": [{"name": "a", "set": {"lights.sun.irradiance": 1}}, 2]}})", "grid.l[1]");
  ExpectInputError("range", R"({"name": "x", "base": )" + kBase +
                                R"(, "random": {"count": 2, "ranges": {"boxes[0].yaw": [5, 1]}}})", "random.ranges.boxes[0].yaw");
  ExpectInputError("dup", R"({"name": "x", "base": )" + kBase + R"(, "grid": {"boxes[0].yaw": [1, 1]}})", "grid.boxes[0].yaw[1]");
  // A value the scene parser rejects: named with the scene.
  ExpectInputError("scene", R"({"name": "x", "base": )" + kBase + R"(, "grid": {"camera.width": [-5]}})", "camera.width");
}

TEST(Sweep, ShardFromFlagSlurmAndKubernetes) {
  ::unsetenv("SLURM_ARRAY_TASK_ID");
  ::unsetenv("SLURM_ARRAY_TASK_COUNT");
  ::unsetenv("SLURM_ARRAY_TASK_MIN");
  ::unsetenv("JOB_COMPLETION_INDEX");
  Shard s = ResolveShard("", 0);
  EXPECT_EQ(s.index, 0);
  EXPECT_EQ(s.count, 1);
  s = ResolveShard("3/8", 0);
  EXPECT_EQ(s.index, 3);
  EXPECT_EQ(s.count, 8);
  EXPECT_THROW(ResolveShard("8/8", 0), InputError);
  EXPECT_THROW(ResolveShard("x", 0), InputError);
  ::setenv("SLURM_ARRAY_TASK_ID", "5", 1);
  ::setenv("SLURM_ARRAY_TASK_COUNT", "4", 1);
  ::setenv("SLURM_ARRAY_TASK_MIN", "3", 1);
  s = ResolveShard("", 0);
  EXPECT_EQ(s.index, 2);
  EXPECT_EQ(s.count, 4);
  EXPECT_EQ(s.source, "slurm");
  EXPECT_EQ(ResolveShard("1/2", 0).index, 1);  // the flag wins
  ::unsetenv("SLURM_ARRAY_TASK_ID");
  ::unsetenv("SLURM_ARRAY_TASK_COUNT");
  ::unsetenv("SLURM_ARRAY_TASK_MIN");
  ::setenv("JOB_COMPLETION_INDEX", "6", 1);
  EXPECT_THROW(ResolveShard("", 0), InputError);  // needs --shards
  s = ResolveShard("", 10);
  EXPECT_EQ(s.index, 6);
  EXPECT_EQ(s.count, 10);
  EXPECT_EQ(s.source, "kubernetes");
  EXPECT_THROW(ResolveShard("", 5), InputError);
  ::unsetenv("JOB_COMPLETION_INDEX");
}

}  // namespace
}  // namespace stepover::eval
