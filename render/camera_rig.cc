// The rectified parallel rig and the sun direction (declared in render/scene.h).
#include <cmath>

#include "render/scene.h"

namespace stepover::render {

Pose CameraSpec::LeftPose() const {
  Pose p;
  p.R = CameraRotation(yaw, pitch, roll);
  p.t = position;
  return p;
}

Pose CameraSpec::RightPose() const {
  // Same orientation, optical centre `baseline` metres along the left camera's +x.
  Pose p = LeftPose();
  p.t += p.R.col(0) * baseline;
  return p;
}

Eigen::Vector3d SunSpec::Direction() const {
  const double az = Deg2Rad(azimuth), el = Deg2Rad(elevation);
  return Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
}

}  // namespace stepover::render
