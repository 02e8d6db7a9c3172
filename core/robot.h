#pragma once
// The robot block, read the same way wherever it appears: a scene's `robot` key,
// robot.json beside a rendered pair, and `measure --robot FILE`.
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "core/decision.h"

namespace stepover {

// Parses {"max_step_height", "max_step_length", "foot_length", "clearance"}: each key
// optional (RobotSpec's default), a finite number in [0, 10] metres; any other key is
// an error. `key` is the block's key path in errors ("robot", or "" at a file's top
// level). Throws InputError naming `file`, the key and what was expected.
RobotSpec ParseRobot(const nlohmann::json& j, const std::string& file, const std::string& key);

// A robot file's JSON (`measure --robot`, robot.json): the block at the top level, or
// under "robot" (so a scene file also serves; its other keys are not read).
RobotSpec ParseRobotFile(const nlohmann::json& j, const std::string& file);

// The block as robot.json holds it (every key).
nlohmann::json RobotToJson(const RobotSpec& robot);

}  // namespace stepover
