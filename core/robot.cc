#include "core/robot.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "core/error.h"

namespace stepover {
namespace {

constexpr double kMaxMetres = 10.0;

std::string Shown(const nlohmann::json& v) {
  std::string s = v.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  return s.size() > 40 ? s.substr(0, 37) + "..." : s;
}

}  // namespace

RobotSpec ParseRobot(const nlohmann::json& j, const std::string& file, const std::string& key) {
  const std::string where = key.empty() ? std::string("(top level)") : key;
  if (!j.is_object())
    throw InputError(file, where, "an object {max_step_height, max_step_length, foot_length, clearance}, got " + Shown(j));
  RobotSpec r;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string k = key.empty() ? it.key() : key + "." + it.key();
    double* field = nullptr;
    if (it.key() == "max_step_height") field = &r.max_step_height;
    else if (it.key() == "max_step_length") field = &r.max_step_length;
    else if (it.key() == "foot_length") field = &r.foot_length;
    else if (it.key() == "clearance") field = &r.clearance;
    else throw InputError(file, k, "one of max_step_height, max_step_length, foot_length, clearance (unknown key)");
    const nlohmann::json& v = it.value();
    const double d = v.is_number() ? v.get<double>() : NAN;
    if (!(std::isfinite(d) && d >= 0 && d <= kMaxMetres))
      throw InputError(file, k, "a number in [0, 10] (metres), got " + Shown(v));
    *field = d;
  }
  return r;
}

RobotSpec ParseRobotFile(const nlohmann::json& j, const std::string& file) {
  if (j.is_object() && j.contains("robot")) return ParseRobot(j["robot"], file, "robot");
  return ParseRobot(j, file, "");
}

nlohmann::json RobotToJson(const RobotSpec& r) {
  return {{"max_step_height", r.max_step_height},
          {"max_step_length", r.max_step_length},
          {"foot_length", r.foot_length},
          {"clearance", r.clearance}};
}

}  // namespace stepover
