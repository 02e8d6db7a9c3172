#include "core/decision.h"

namespace stepover {

Decision Decide(const RobotSpec& robot, double height, double extent_along_walk) {
  Decision d;
  d.step_height = height + robot.clearance;
  d.step_length = extent_along_walk + robot.foot_length + 2.0 * robot.clearance;
  d.crossable = d.step_height <= robot.max_step_height && d.step_length <= robot.max_step_length;
  return d;
}

}  // namespace stepover
