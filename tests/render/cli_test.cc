// `stepover render SCENE --out DIR` (issue 2, item 7): help, exit codes, outputs.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "test_scenes.h"

namespace stepover::render {
namespace {
namespace cli_test {

// Runs a shell command; returns its exit code, stderr+stdout in *out.
int RunStepover(const std::string& args, std::string* out) {
  const std::string log = testing::TestDir("cli") + "/log.txt";
  std::filesystem::create_directories(testing::TestDir("cli"));
  const int rc = std::system((std::string(STEPOVER_BINARY) + " " + args + " > " + log + " 2>&1").c_str());
  *out = ReadFile(log);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string WriteScene(const std::string& name, const nlohmann::json& j) {
  const std::string path = testing::TestDir("cli") + "/" + name + ".json";
  std::filesystem::create_directories(testing::TestDir("cli"));
  std::ofstream(path) << j.dump(2);
  return path;
}

nlohmann::json SmallSceneJson() {
  nlohmann::json j = nlohmann::json::parse(ReadFile(testing::SceneFile("paper_box")));
  j["camera"]["width"] = 160;
  j["camera"]["height"] = 120;
  j["camera"]["fx"] = j["camera"]["fy"] = 150.0;
  j["camera"]["cx"] = 79.5;
  j["camera"]["cy"] = 59.5;
  j["render"]["spp"] = 1;
  return j;
}

TEST(RenderCli, Help) {
  std::string out;
  EXPECT_EQ(RunStepover("render --help", &out), 0);
  for (const char* flag : {"--out", "--threads", "scene"}) EXPECT_NE(out.find(flag), std::string::npos) << flag << "\n" << out;
}

TEST(RenderCli, RendersEveryFile) {
  const std::string dir = testing::TestDir("cli") + "/out";
  std::filesystem::remove_all(dir);
  std::string out;
  ASSERT_EQ(RunStepover("render " + WriteScene("small", SmallSceneJson()) + " --out " + dir + " --threads 2", &out), 0) << out;
  for (const char* f : {"left.png", "right.png", "calib.yml", "calib.txt", "depth_left.exr", "depth_right.exr", "disp0.pfm",
                        "disp1.pfm", "mask_left.png", "mask_right.png", "occlusion_left.png", "robot.json", "truth.json"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
  // No temporary files left behind by the atomic writes.
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 13);
  const auto truth = nlohmann::json::parse(ReadFile(dir + "/truth.json"));
  EXPECT_EQ(truth["scene"]["camera"]["width"], 160);
  // robot.json beside the pair is the scene's robot (what `measure` reads, not truth.json).
  const auto robot = nlohmann::json::parse(ReadFile(dir + "/robot.json"));
  EXPECT_EQ(robot, truth["scene"]["robot"]);
  EXPECT_FALSE(truth.contains("calib_truth"));  // no prior: calib.yml is the truth
}

TEST(RenderCli, BadInputExitsTwoNamingTheKey) {
  std::string out;
  nlohmann::json j = SmallSceneJson();
  j["boxes"][0]["colour"] = 1;
  EXPECT_EQ(RunStepover("render " + WriteScene("bad_key", j) + " --out " + testing::TestDir("cli") + "/bad", &out), 2);
  EXPECT_NE(out.find("boxes[0].colour"), std::string::npos) << out;
  EXPECT_EQ(RunStepover("render /nonexistent/scene.json --out " + testing::TestDir("cli") + "/bad", &out), 2);
  EXPECT_NE(out.find("/nonexistent/scene.json"), std::string::npos) << out;
  EXPECT_EQ(RunStepover("render " + WriteScene("ok", SmallSceneJson()), &out), 2);  // --out missing
  EXPECT_FALSE(std::filesystem::exists(testing::TestDir("cli") + "/bad/truth.json"));
}

}  // namespace cli_test
}  // namespace
}  // namespace stepover::render
