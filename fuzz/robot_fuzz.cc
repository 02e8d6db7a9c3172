// libFuzzer target: the robot block (core/robot.h) as `measure --robot` / robot.json
// read it (ParseRobotFile) and as the scene parser reads a scene's `robot` key: one
// parser, so both must accept the same blocks with the same values and reject the
// same ones with the same message.
#include <cstddef>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json.h"
#include "core/robot.h"
#include "fuzz/fuzz_util.h"
#include "render/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace stepover;
  nlohmann::json j;
  try {
    j = ParseJsonText(fuzz::AsString(data, size), "robot.json");
  } catch (const InputError&) {
    return 0;
  }
  try {
    ParseRobotFile(j, "robot.json");  // the block at the top level, or under "robot"
  } catch (const InputError&) {
  }
  const nlohmann::json scene = {{"robot", j}};
  std::string file_error, scene_error;
  RobotSpec a, b;
  try {
    a = ParseRobotFile(scene, "robot.json");
  } catch (const InputError& e) {
    file_error = e.what();
  }
  try {
    b = render::ParseScene(scene, "robot.json", fuzz::ScratchDir()).robot;
  } catch (const InputError& e) {
    scene_error = e.what();
  }
  STEPOVER_FUZZ_EXPECT(file_error == scene_error);
  STEPOVER_FUZZ_EXPECT(a.max_step_height == b.max_step_height && a.max_step_length == b.max_step_length &&
                       a.foot_length == b.foot_length && a.clearance == b.clearance);
  return 0;
}
