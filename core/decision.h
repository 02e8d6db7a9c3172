#pragma once
// The crossing decision (method.md step 7), shared by ground truth and measurement.
namespace stepover {

struct RobotSpec {
  double max_step_height = 0.15;  // highest foot lift (m)
  double max_step_length = 0.30;  // longest stride (m)
  double foot_length = 0.12;      // sole length (m)
  double clearance = 0.02;        // margin kept over and around the obstacle (m)
};

struct Decision {
  bool crossable = false;
  double step_height = 0;  // foot lift needed: obstacle height + clearance
  double step_length = 0;  // stride needed: extent along the walk + foot length + 2 clearances
};

// `height`: obstacle height; `extent_along_walk`: its footprint's extent along the
// walking direction. The swing foot leaves from `clearance` before the near face and
// lands with its heel `clearance` past the far face, so the stride (toe to toe) is
// extent + foot_length + 2 * clearance.
Decision Decide(const RobotSpec& robot, double height, double extent_along_walk);

}  // namespace stepover
