#include "core/geometry.h"

#include <cmath>

namespace stepover {

Eigen::Matrix3d CameraRotation(double yaw_deg, double pitch_deg, double roll_deg) {
  const double y = Deg2Rad(yaw_deg), p = Deg2Rad(pitch_deg), r = Deg2Rad(roll_deg);
  const Eigen::Vector3d forward(std::cos(y) * std::cos(p), std::sin(y) * std::cos(p), -std::sin(p));
  const Eigen::Vector3d right0(std::sin(y), -std::cos(y), 0.0);
  const Eigen::Vector3d down0 = forward.cross(right0);
  const Eigen::Vector3d right = std::cos(r) * right0 + std::sin(r) * down0;
  const Eigen::Vector3d down = -std::sin(r) * right0 + std::cos(r) * down0;
  Eigen::Matrix3d R;
  R.col(0) = right;
  R.col(1) = down;
  R.col(2) = forward;
  return R;
}

Plane FloorInCamera(const Pose& cam) {
  // n_w . X_w = 0 with X_w = R X_c + t  =>  (R^T n_w) . X_c + n_w . t = 0.
  Plane p;
  p.n = cam.R.transpose() * Eigen::Vector3d::UnitZ();
  p.d = cam.t.z();
  return p;
}

std::array<Eigen::Vector3d, 8> Box::Corners() const {
  const double c = std::cos(Deg2Rad(yaw_deg)), s = std::sin(Deg2Rad(yaw_deg));
  const double hx = size_x / 2, hy = size_y / 2;
  const double lx[4] = {-hx, hx, hx, -hx}, ly[4] = {-hy, -hy, hy, hy};
  std::array<Eigen::Vector3d, 8> out;
  for (int k = 0; k < 8; ++k) {
    const int i = k % 4;
    out[k] = Eigen::Vector3d(cx + c * lx[i] - s * ly[i], cy + s * lx[i] + c * ly[i], k < 4 ? 0.0 : size_z);
  }
  return out;
}

double Box::ExtentAlongX() const {
  const double a = Deg2Rad(yaw_deg);
  return std::abs(size_x * std::cos(a)) + std::abs(size_y * std::sin(a));
}

bool FootprintsOverlap(const Box& a, const Box& b) {
  const auto ca = a.Corners(), cb = b.Corners();
  auto axes = [](const Box& bx) {
    const double t = Deg2Rad(bx.yaw_deg);
    return std::array<Eigen::Vector2d, 2>{Eigen::Vector2d(std::cos(t), std::sin(t)),
                                          Eigen::Vector2d(-std::sin(t), std::cos(t))};
  };
  for (const auto& ax : {axes(a), axes(b)}) {
    for (const auto& n : ax) {
      double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
      for (int i = 0; i < 4; ++i) {
        const double pa = n.dot(ca[i].head<2>()), pb = n.dot(cb[i].head<2>());
        amin = std::min(amin, pa), amax = std::max(amax, pa);
        bmin = std::min(bmin, pb), bmax = std::max(bmax, pb);
      }
      if (amax <= bmin || bmax <= amin) return false;  // touching is not intersecting
    }
  }
  return true;
}

FloorFrame MakeFloorFrame(const Plane& floor) {
  FloorFrame f;
  const Eigen::Vector3d z = floor.n.normalized();
  Eigen::Vector3d x = Eigen::Vector3d::UnitZ() - z * z.z();  // optical axis projected on the floor
  if (x.norm() < 1e-9) x = Eigen::Vector3d::UnitX() - z * z.x();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  f.R.row(0) = x;
  f.R.row(1) = y;
  f.R.row(2) = z;
  // The foot of the camera centre (the camera-frame origin) on the plane.
  f.origin = -floor.d * z;
  return f;
}

}  // namespace stepover
