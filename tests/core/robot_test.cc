// The robot block (core/robot.h): one strict parser for a scene's `robot`, robot.json
// and `measure --robot`: unknown keys are errors, values are numbers in [0, 10] m.
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/robot.h"
#include "tests/run_stepover.h"

namespace stepover {
namespace {
namespace robot_test {
namespace fs = std::filesystem;
using nlohmann::json;

std::string ErrorOf(const json& j) {
  try {
    ParseRobotFile(j, "robot.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Robot, DefaultsTopLevelOrUnderRobot) {
  const RobotSpec d;
  RobotSpec r = ParseRobotFile(json::parse(R"({"clearance": 0.03})"), "robot.json");
  EXPECT_DOUBLE_EQ(r.clearance, 0.03);
  EXPECT_DOUBLE_EQ(r.max_step_height, d.max_step_height);
  r = ParseRobotFile(json::parse(R"({"name": "a scene", "robot": {"max_step_height": 0.2}})"), "scene.json");
  EXPECT_DOUBLE_EQ(r.max_step_height, 0.2);
  EXPECT_DOUBLE_EQ(r.clearance, d.clearance);
  // Written back, every key, and read again the same.
  const RobotSpec back = ParseRobotFile(RobotToJson(r), "robot.json");
  EXPECT_DOUBLE_EQ(back.max_step_height, 0.2);
  EXPECT_EQ(RobotToJson(r).size(), 4u);
}

TEST(Robot, BadBlocksNameTheFileAndTheKey) {
  EXPECT_EQ(ErrorOf(json::parse(R"({"clearence": 0.02})")),
            "robot.json: clearence: expected one of max_step_height, max_step_length, foot_length, clearance (unknown key)");
  EXPECT_EQ(ErrorOf(json::parse(R"({"robot": {"clearance": -0.01}})")),
            "robot.json: robot.clearance: expected a number in [0, 10] (metres), got -0.01");
  EXPECT_EQ(ErrorOf(json::parse(R"({"foot_length": "0.12"})")),
            "robot.json: foot_length: expected a number in [0, 10] (metres), got \"0.12\"");
  EXPECT_EQ(ErrorOf(json::parse(R"({"max_step_height": 11})")),
            "robot.json: max_step_height: expected a number in [0, 10] (metres), got 11");
  EXPECT_NE(ErrorOf(json::parse("[0.15]")).find("robot.json: (top level): expected an object"), std::string::npos);
  EXPECT_NE(ErrorOf(json::parse(R"({"robot": null})")).find("robot.json: robot: expected an object"), std::string::npos);
}

TEST(Robot, MeasureExitsTwoOnABadRobotFileBeforeReadingImages) {
  const char* t = std::getenv("STEPOVER_TEST_TMP");
  const fs::path dir = fs::path(t ? t : "/tmp") / "robot_test";
  fs::create_directories(dir);
  const std::string robot = (dir / "bad_robot.json").string();
  WriteFileAtomic(robot, R"({"max_step_height": 0.15, "clearance": -1})");
  int rc = 0;
  const std::string out = test_util::RunStepover("measure " + dir.string() + " --robot " + robot, &rc,
                                                 test_util::Stderr::kCapture);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_EQ(out, "stepover: " + robot + ": clearance: expected a number in [0, 10] (metres), got -1\n");
}

}  // namespace robot_test
}  // namespace
}  // namespace stepover
