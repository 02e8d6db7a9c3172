#pragma once
// Frames (contract): world Z up, floor Z = 0, X the walking direction; camera frame
// OpenCV's (x right, y down, z forward). Angles in degrees at the interfaces.
#include <array>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace stepover {

constexpr double kPi = 3.14159265358979323846;
inline double Deg2Rad(double d) { return d * kPi / 180.0; }
inline double Rad2Deg(double r) { return r * 180.0 / kPi; }

// A rigid pose: X_world = R * X_cam + t (camera-to-world).
struct Pose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d ToWorld(const Eigen::Vector3d& x_cam) const { return R * x_cam + t; }
  Eigen::Vector3d ToCamera(const Eigen::Vector3d& x_world) const { return R.transpose() * (x_world - t); }
};

// Camera-to-world rotation of a camera at yaw (about world Z from +X), pitch (down
// positive) and roll (about the optical axis, clockwise in the image positive).
// Columns are the camera's x (right), y (down), z (forward) axes in world coordinates.
Eigen::Matrix3d CameraRotation(double yaw_deg, double pitch_deg, double roll_deg);

// Plane n.X + d = 0 with n unit.
struct Plane {
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  double d = 0;
  double SignedDistance(const Eigen::Vector3d& x) const { return n.dot(x) + d; }
};

// The floor Z = 0 seen from a camera with pose `cam`: the plane in that camera's
// frame, normal pointing up (towards the camera side).
Plane FloorInCamera(const Pose& cam);

// A box standing on the floor: footprint centre (x, y), yaw about Z, and its
// extent along its own x (length), y (width), z (height).
struct Box {
  double cx = 0, cy = 0, yaw_deg = 0;
  double size_x = 0, size_y = 0, size_z = 0;
  // The 8 corners in world coordinates: bottom 4 (z = 0) counter-clockwise from
  // (-x,-y), then the top 4 in the same order.
  std::array<Eigen::Vector3d, 8> Corners() const;
  // Contract: length >= width are the two horizontal sides, longer first.
  double length() const { return size_x >= size_y ? size_x : size_y; }
  double width() const { return size_x >= size_y ? size_y : size_x; }
  double height() const { return size_z; }
  // Extent of the footprint along world X (the walking direction).
  double ExtentAlongX() const;
};

// True when the two footprints (oriented rectangles) overlap (separating axis test).
bool FootprintsOverlap(const Box& a, const Box& b);

// A frame aligned with the floor, built from a floor plane in camera coordinates:
// origin below the camera centre, Z up (the plane normal), X the camera's forward
// axis projected on the floor. Maps camera-frame points to floor-frame points.
struct FloorFrame {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // rows: X, Y, Z axes in camera coordinates
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // in camera coordinates
  Eigen::Vector3d FromCamera(const Eigen::Vector3d& x_cam) const { return R * (x_cam - origin); }
  Eigen::Vector3d ToCamera(const Eigen::Vector3d& x_floor) const { return R.transpose() * x_floor + origin; }
};
FloorFrame MakeFloorFrame(const Plane& floor_in_camera);

}  // namespace stepover
