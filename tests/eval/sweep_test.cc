// Sweep expansion: counts, names, seeds independent of shard and order, named levels,
// random draws, strict errors, shard selection from flags and the environment; and the
// robust method on broad-sweep scenes (the last tests).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/geometry.h"
#include "eval/sweep.h"
#include "pipeline/robust/robust_method.h"
#include "pipeline/stereo_input.h"
#include "tests/render_cache.h"

namespace stepover::eval {
namespace {
namespace sweep_test {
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

// random.choices (weighted named levels with their own ranges, and plain values),
// random.require (boxes in view, bounded disparity) and split: deterministic per scene,
// in range, constraints met, halves by seed.
TEST(Sweep, ChoicesRequireAndSplit) {
  const std::string path = WriteSweep("choices", R"({"name": "ch", "base": )" + kBase + R"(,
    "split": {"tune": 0.5},
    "random": {"count": 60,
      "require": {"boxes_in_view": 8, "max_disparity_frac": 0.15},
      "choices": {
        "rig": [{"name": "low", "weight": 3, "ranges": {"camera.position[2]": [0.30, 0.35]}},
                {"name": "high", "set": {"camera.pitch": 40.0}, "ranges": {"camera.position[2]": [0.6, 0.7]}}],
        "sensor.noise.read_sigma": [0, 4]},
      "ranges": {"boxes[0].position[0]": [0.2, 1.5]}}})");
  const Sweep s = LoadSweep(path);
  ASSERT_EQ(s.NumScenes(), 60);
  const std::vector<std::string> names = s.FactorNames();
  const std::vector<std::string> want = {"rig", "sensor.noise.read_sigma", "boxes[0].position[0]", "camera.position[2]",
                                         "split"};
  EXPECT_EQ(names, want);
  int low = 0, tune = 0, redrawn = 0;
  std::set<double> noise;
  for (int i = 0; i < s.NumScenes(); ++i) {
    const SweepItem it = ExpandItem(s, i);
    EXPECT_EQ(it.scene_json, ExpandItem(s, i).scene_json);  // deterministic
    const std::string rig = it.factors[0].second.get<std::string>();
    const double h = it.scene_json["camera"]["position"][2].get<double>();
    if (rig == "low") {
      ++low;
      EXPECT_GE(h, 0.30);
      EXPECT_LT(h, 0.35);
    } else {
      EXPECT_EQ(rig, "high");
      EXPECT_GE(h, 0.6);
      EXPECT_DOUBLE_EQ(it.scene_json["camera"]["pitch"].get<double>(), 40.0);
    }
    noise.insert(it.scene_json["sensor"]["noise"]["read_sigma"].get<double>());
    if (it.factors.back().second == "tune") ++tune;
    EXPECT_EQ(it.factors.back().second.get<std::string>(), SplitOf(it.seed, 0.5));
    redrawn += it.attempt > 0;
    // The constraints hold on the drawn scene: corners inside both images, disparity bounded.
    const render::Scene scene = BuildScene(s, it);
    const Pose eyes[2] = {scene.camera.LeftPose(), scene.camera.RightPose()};
    for (const auto& c : scene.boxes[0].AsBox().Corners())
      for (int e = 0; e < 2; ++e) {
        const Eigen::Vector3d x = eyes[e].ToCamera(c);
        const double u = scene.camera.fx * x.x() / x.z() + scene.camera.cx;
        const double v = scene.camera.fy * x.y() / x.z() + scene.camera.cy;
        EXPECT_GE(u, 8 - 1e-9);
        EXPECT_LE(u, 639 - 8 + 1e-9);
        EXPECT_GE(v, 8 - 1e-9);
        EXPECT_LE(v, 479 - 8 + 1e-9);
        EXPECT_LE(scene.camera.fx * scene.camera.baseline / x.z(), 0.15 * 640 + 1e-9);
      }
  }
  EXPECT_GT(low, 30);  // weight 3 : 1
  EXPECT_LT(low, 58);
  EXPECT_EQ(noise, (std::set<double>{0.0, 4.0}));
  EXPECT_GT(tune, 15);
  EXPECT_LT(tune, 45);
  EXPECT_GT(redrawn, 0);  // 0.2-1.5 m puts some boxes out of view: they were drawn again
  // Attempt 0 draws as a sweep without `require` does (old sweeps keep their scenes).
  const std::string plain = WriteSweep("plain", R"({"name": "ch", "base": )" + kBase + R"(,
    "random": {"count": 60, "ranges": {"boxes[0].position[0]": [0.2, 1.5]}}})");
  const std::string plain2 = WriteSweep("plain2", R"({"name": "ch", "base": )" + kBase + R"(,
    "random": {"count": 60, "require": {"boxes_in_view": 0, "max_attempts": 1}, "ranges": {"boxes[0].position[0]": [0.2, 1.5]}}})");
  const Sweep a = LoadSweep(plain);
  // With one attempt, a scene whose box leaves the image is an error naming random.require.
  const Sweep b = LoadSweep(plain2);
  bool failed = false;
  for (int i = 0; i < b.NumScenes() && !failed; ++i) {
    try {
      const SweepItem it = ExpandItem(b, i);
      EXPECT_EQ(it.scene_json, ExpandItem(a, i).scene_json);
    } catch (const InputError& e) {
      failed = true;
      EXPECT_NE(std::string(e.what()).find("random.require"), std::string::npos) << e.what();
    }
  }
  EXPECT_TRUE(failed);
}

TEST(Sweep, BadChoicesNameTheKey) {
  ExpectInputError("ch_empty", R"({"name": "x", "base": )" + kBase + R"(, "random": {"count": 1, "choices": {"a": []}}})",
                   "random.choices.a");
  ExpectInputError("ch_weight", R"({"name": "x", "base": )" + kBase +
                                   R"(, "random": {"count": 1, "choices": {"a": [{"name": "p", "weight": 0}]}}})",
                   "random.choices.a[0].weight");
  ExpectInputError("ch_key", R"({"name": "x", "base": )" + kBase +
                                R"(, "random": {"count": 1, "choices": {"a": [{"name": "p", "sets": {}}]}}})",
                   "random.choices.a[0].sets");
  ExpectInputError("ch_path", R"({"name": "x", "base": )" + kBase +
                                 R"(, "random": {"count": 1, "choices": {"a": [{"name": "p", "set": {"boxes[4].yaw": 1}}]}}})",
                   "boxes[4].yaw");
  ExpectInputError("req", R"({"name": "x", "base": )" + kBase +
                              R"(, "random": {"count": 1, "ranges": {"boxes[0].yaw": [0, 1]}, "require": {"in_view": 1}}})",
                   "random.require.in_view");
  ExpectInputError("split", R"({"name": "x", "base": )" + kBase + R"(, "split": {"tune": 1.5}})", "split");
}

TEST(Sweep, BroadSweepHasAtLeast400ScenesInBothHalves) {
  const Sweep s = LoadSweep(std::string(STEPOVER_SOURCE_DIR) + "/scenes/sweeps/broad.json");
  EXPECT_GE(s.NumScenes(), 400);
  std::set<std::string> seen_floor, seen_camera;
  int test = 0;
  for (int i = 0; i < s.NumScenes(); ++i) {
    const SweepItem it = ExpandItem(s, i);
    for (const auto& [k, v] : it.factors) {
      if (k == "floor") seen_floor.insert(v.get<std::string>());
      if (k == "camera") seen_camera.insert(v.get<std::string>());
      if (k == "split" && v == "test") ++test;
    }
  }
  EXPECT_EQ(seen_floor.size(), 10u);  // every floor level drawn
  EXPECT_EQ(seen_camera.size(), 6u);
  EXPECT_GT(test, s.NumScenes() * 2 / 5);
  EXPECT_LT(test, s.NumScenes() * 3 / 5);
}

// random.like: the CI sweep draws new scenes from the broad sweep's space (its choices,
// ranges and require), seeded by its own name; a choice of its own replaces one by name.
TEST(Sweep, RandomLikeDrawsFromAnotherSweepsSpace) {
  const std::string src = STEPOVER_SOURCE_DIR;
  const Sweep broad = LoadSweep(src + "/scenes/sweeps/broad.json");
  const Sweep ci = LoadSweep(src + "/scenes/sweeps/ci_broad.json");
  EXPECT_EQ(ci.NumScenes(), 24);
  EXPECT_EQ(ci.tune_fraction, -1);  // no split: every draw is new
  std::vector<std::string> broad_factors = broad.FactorNames();
  broad_factors.pop_back();  // split
  EXPECT_EQ(ci.FactorNames(), broad_factors);
  EXPECT_EQ(ci.require.boxes_in_view_px, broad.require.boxes_in_view_px);
  std::set<uint64_t> broad_seeds;
  for (int i = 0; i < broad.NumScenes(); ++i) broad_seeds.insert(ExpandItem(broad, i).seed);
  for (int i = 0; i < ci.NumScenes(); ++i) EXPECT_FALSE(broad_seeds.count(ExpandItem(ci, i).seed)) << i;
  const std::string path = WriteSweep("like", std::string(R"({"name": "likes", "base": )") + kBase +
                                                  R"(, "random": {"like": ")" + src +
                                                  R"(/scenes/sweeps/broad.json", "count": 5,
      "choices": {"camera": [{"name": "only", "set": {"camera.fx": 555.0}}]}}})");
  const Sweep s = LoadSweep(path);
  EXPECT_EQ(s.NumScenes(), 5);
  for (int i = 0; i < s.NumScenes(); ++i) {
    const SweepItem it = ExpandItem(s, i);
    EXPECT_EQ(it.scene_json["camera"]["fx"], 555.0);
  }
  const std::string bad = WriteSweep("like_bad", std::string(R"({"name": "likes", "base": )") + kBase +
                                                     R"(, "random": {"like": "nowhere.json", "count": 5}})");
  try {
    LoadSweep(bad);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("random.like"), std::string::npos) << e.what();
  }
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

// The robust method on broad-sweep scenes the tune half showed failing, rendered from
// scenes/sweeps/broad.json exactly as the sweep draws them (tune half: what was chosen
// on them is a fix there, not a result; the test half reports it).
render::StereoPair RenderBroad(const std::string& name) {
  const Sweep sweep = LoadSweep(std::string(STEPOVER_SOURCE_DIR) + "/scenes/sweeps/broad.json");
  for (int i = 0; i < sweep.NumScenes(); ++i) {
    const SweepItem item = ExpandItem(sweep, i);
    if (item.name == name) return stepover::testing::RenderForTest(BuildScene(sweep, item));
  }
  ADD_FAILURE() << "no scene " << name << " in broad.json";
  return {};
}

// A broad-sweep pair as the robust method reads it, with its box's true length and width.
struct BroadCase {
  render::StereoPair pair;
  double length = 0, width = 0;
  pipeline::StereoInput in;
};
BroadCase LoadBroadCase(const std::string& name) {
  BroadCase c;
  c.pair = RenderBroad(name);
  if (c.pair.left.empty()) return c;
  c.length = c.pair.truth.at("boxes").at(0).at("length").get<double>();
  c.width = c.pair.truth.at("boxes").at(0).at("width").get<double>();
  c.in = pipeline::MakeStereoInput(c.pair.left, c.pair.right, c.pair.calib, name);
  return c;
}

// broad_0_r286: a plain grey box on a dark checker floor, 4 DN read noise. The HSI
// segmentation takes the floor around the box (0.26 IoU). The first fit to that region
// leaves its outline 136 px off, so the fit restarts from the region's own box; that
// restart hugs the region, grows to 0.66 x 0.64 m for 0.21 x 0.19 m, and stands on
// thousands of floor points the cameras see. It is not kept (restart_floor_veto), the
// segmentation's fit still explains its outline badly, and the geometric region's fit
// measures the box to a few mm.
TEST(BroadScenes, ARestartOnSeenFloorIsNotKept) {
  const BroadCase c = LoadBroadCase("broad_0_r286");
  ASSERT_FALSE(c.pair.left.empty());
  const double length = c.length, width = c.width;
  const pipeline::StereoInput& in = c.in;
  {
    const pipeline::RobustOptions options;
    pipeline::RobustDetails d;
    const pipeline::Measurement m = pipeline::MeasureRobust(in, options, &d);
    ASSERT_EQ(m.obstacles.size(), 1u) << m.reason;
    const pipeline::Obstacle& o = m.obstacles[0];
    EXPECT_EQ(d.region_source, "geometry");
    EXPECT_NEAR(o.length, length, 0.005);
    EXPECT_NEAR(o.width, width, 0.005);
    const nlohmann::json seg = m.ToJson().at("stages").at("box_fit_segmentation");
    EXPECT_EQ(seg.at("restarts").get<int>(), 2);
    EXPECT_GE(seg.at("restarts_on_floor").get<int>(), 1);
    EXPECT_FALSE(seg.at("restarted").get<bool>());
  }

  // Without the veto the restart is kept: the box is 0.2 m too long, and each extent's
  // sigma must say so (outline_sigma: its outline stays tens of px from most of the
  // region's), about 5 cm here, where its covariance alone puts it to a few mm.
  pipeline::RobustOptions options;
  options.box.restart_floor_veto = false;
  pipeline::RobustDetails d;
  const pipeline::Measurement m = pipeline::MeasureRobust(in, options, &d);
  ASSERT_EQ(m.obstacles.size(), 1u) << m.reason;
  const pipeline::Obstacle& o = m.obstacles[0];
  EXPECT_EQ(d.region_source, "segmentation");
  EXPECT_TRUE(d.box.restarted);
  EXPECT_EQ(d.box.restarts_on_floor, 0);
  EXPECT_GT(o.length - length, 0.2);
  EXPECT_GT(d.box.silhouette_scale_px, 20.0);
  const double excess =
      std::sqrt(std::pow(d.box.silhouette_scale_px, 2) - std::pow(options.box.silhouette_sigma_px, 2));
  EXPECT_NEAR(d.box.sigma_outline, excess * d.box.mean_depth / c.pair.calib.f(), 1e-9);
  EXPECT_GT(d.box.sigma_outline, 0.04);
  EXPECT_GE(*o.sigma_length, d.box.sigma_outline);
  EXPECT_GE(*o.sigma_width, d.box.sigma_outline);
  EXPECT_LT(d.box.sigma_length_cov, 0.01);
  EXPECT_LT(d.box.sigma_width_cov, 0.01);
}

// broad_0_r237: a plain brown box on a dark low-contrast floor, seen far (1.1 m). The
// segmentation's region takes floor beside the box, and the fit to it stands on 235 floor
// points both cameras see, 2 cm and more inside its footprint: 25 / 76 mm too long / wide.
// Solved again with that seen floor kept out of its footprint (silhouette_seen_floor), it
// no longer stands on floor (below the count that flags a box too large), and measures the
// box to a few mm; each extent's 1-sigma holds half of how far that moved it. (That is on
// calib.yml's floor as it stands, the RANSAC fit refused: prior_floor_update off. With the
// belief updated by the cloud, the region holds no floor and the first fit measures it;
// the photometric refinement then widens it by 7 mm on this floor, whose texture the
// images barely show: off in that first check, results/accuracy.md.)
TEST(BroadScenes, SeenFloorIsKeptOutOfTheFootprint) {
  const BroadCase c = LoadBroadCase("broad_0_r237");
  ASSERT_FALSE(c.pair.left.empty());
  const double length = c.length, width = c.width;
  const pipeline::StereoInput& in = c.in;
  {
    pipeline::RobustDetails du;
    pipeline::RobustOptions updated;
    updated.photo_refine = false;
    const pipeline::Measurement mu = pipeline::MeasureRobust(in, updated, &du);
    ASSERT_EQ(mu.obstacles.size(), 1u) << mu.reason;
    EXPECT_TRUE(du.prior_floor.applied) << du.prior_floor.reason;
    EXPECT_FALSE(du.box.floor_refit);
    EXPECT_NEAR(mu.obstacles[0].length, length, 0.008);
    EXPECT_NEAR(mu.obstacles[0].width, width, 0.008);
  }
  // The refit is what this checks, from the fit to the region: without the start turned 45
  // deg, whose lower cost here (calib.yml's floor as it stands) takes a box 46 / 49 mm too
  // long / wide that stands on no seen floor (results/accuracy.md).
  pipeline::RobustOptions base;
  base.prior_floor_update = false;
  base.box.diagonal_start_deg = 0;
  pipeline::RobustDetails d;
  const pipeline::Measurement m = pipeline::MeasureRobust(in, base, &d);
  ASSERT_EQ(m.obstacles.size(), 1u) << m.reason;
  const pipeline::Obstacle& o = m.obstacles[0];
  EXPECT_TRUE(d.box.floor_refit);
  EXPECT_GT(d.box.floor_refit_under[0], 200);
  EXPECT_EQ(d.box.floor_refit_under[1], 0);
  EXPECT_NEAR(o.length, length, 0.005);
  EXPECT_NEAR(o.width, width, 0.015);
  EXPECT_FALSE(d.box.restarted);
  EXPECT_GT(std::max(d.box.floor_refit_shift[0], d.box.floor_refit_shift[1]), 0.03);
  // Each extent's own: the fit's sigma holds half of its shift, in quadrature.
  EXPECT_GE(d.box.sigma_length, 0.5 * d.box.floor_refit_shift[0]);
  EXPECT_GE(d.box.sigma_width, 0.5 * d.box.floor_refit_shift[1]);
  EXPECT_GT(d.box.sigma_length, std::hypot(d.box.sigma_length_cov, 0.5 * d.box.floor_refit_shift[0]) - 1e-12);
  EXPECT_GT(d.box.sigma_width, std::hypot(d.box.sigma_width_cov, 0.5 * d.box.floor_refit_shift[1]) - 1e-12);

  pipeline::RobustOptions off = base;
  off.silhouette_seen_floor = false;
  pipeline::RobustDetails d0;
  const pipeline::Measurement m0 = pipeline::MeasureRobust(in, off, &d0);
  ASSERT_EQ(m0.obstacles.size(), 1u) << m0.reason;
  EXPECT_FALSE(d0.box.floor_refit);
  EXPECT_GT(std::abs(m0.obstacles[0].width - width), 0.05);
}

// broad_0_r176: a plain box on carpet, 0.25 x 0.24 m. Its points are mostly its outline,
// and their minimum-area rectangle lies along the footprint's diagonal: the fit from it
// stays 31 deg off in yaw, 44 / 41 mm too long / too short. The start turned 45 deg from
// that rectangle reaches a cost under 0.9 times the first fit's and measures the box.
TEST(BroadScenes, TheDiagonalStartTakesTheBoxsYaw) {
  const BroadCase c = LoadBroadCase("broad_0_r176");
  ASSERT_FALSE(c.pair.left.empty());
  const nlohmann::json& tb = c.pair.truth.at("boxes").at(0);
  const auto& w = tb.at("corners_world");
  const double yaw_true = std::atan2(w[1][1].get<double>() - w[0][1].get<double>(),
                                     w[1][0].get<double>() - w[0][0].get<double>());
  // The yaw error of a fitted box (floor frame, which the prior keeps within a degree of
  // the world's), modulo a quarter turn.
  auto yaw_error_deg = [&](const pipeline::RobustDetails& d) {
    const double e = std::remainder(Deg2Rad(d.box.box.yaw_deg) - yaw_true, kPi / 2);
    return std::abs(Rad2Deg(e));
  };
  pipeline::RobustDetails d;
  const pipeline::Measurement m = pipeline::MeasureRobust(c.in, pipeline::RobustOptions{}, &d);
  ASSERT_EQ(m.obstacles.size(), 1u) << m.reason;
  EXPECT_TRUE(d.box.diagonal);
  EXPECT_LT(yaw_error_deg(d), 2.0);
  EXPECT_NEAR(m.obstacles[0].length, c.length, 0.005);
  EXPECT_NEAR(m.obstacles[0].width, c.width, 0.005);

  pipeline::RobustOptions off;
  off.box.diagonal_start_deg = 0;
  pipeline::RobustDetails d0;
  const pipeline::Measurement m0 = pipeline::MeasureRobust(c.in, off, &d0);
  ASSERT_EQ(m0.obstacles.size(), 1u) << m0.reason;
  EXPECT_FALSE(d0.box.diagonal);
  EXPECT_GT(yaw_error_deg(d0), 15.0);
  EXPECT_GT(std::max(std::abs(m0.obstacles[0].length - c.length), std::abs(m0.obstacles[0].width - c.width)), 0.03);
}

}  // namespace sweep_test
}  // namespace
}  // namespace stepover::eval
