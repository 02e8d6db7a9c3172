// Frames, floor plane, box corners, footprint overlap, crossing decision.
#include <cmath>

#include <gtest/gtest.h>

#include "core/decision.h"
#include "core/geometry.h"

namespace stepover {
namespace {
namespace geometry_test {

TEST(Geometry, CameraRotationConventions) {
  // Level camera looking along +X: right = -Y, down = -Z, forward = +X.
  const Eigen::Matrix3d R0 = CameraRotation(0, 0, 0);
  EXPECT_TRUE(R0.col(0).isApprox(Eigen::Vector3d(0, -1, 0)));
  EXPECT_TRUE(R0.col(1).isApprox(Eigen::Vector3d(0, 0, -1)));
  EXPECT_TRUE(R0.col(2).isApprox(Eigen::Vector3d(1, 0, 0)));
  // Pitched down 30 deg: forward points below the horizon; right-handed, orthonormal.
  const Eigen::Matrix3d R = CameraRotation(20, 30, 5);
  EXPECT_NEAR((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
  EXPECT_NEAR(R.determinant(), 1, 1e-12);
  EXPECT_NEAR(R.col(2).z(), -std::sin(Deg2Rad(30)), 1e-12);
}

TEST(Geometry, FloorInCameraAndFloorFrame) {
  Pose cam{CameraRotation(10, 30, 0), Eigen::Vector3d(0.1, 0.2, 0.4)};
  const Plane p = FloorInCamera(cam);
  EXPECT_NEAR(p.d, 0.4, 1e-12);
  // A floor point in the world is on the plane in camera coordinates.
  const Eigen::Vector3d xw(0.7, -0.3, 0), xc = cam.ToCamera(xw);
  EXPECT_NEAR(p.SignedDistance(xc), 0, 1e-12);
  // The camera centre is 0.4 m above it, on the normal's side.
  EXPECT_NEAR(p.SignedDistance(Eigen::Vector3d::Zero()), 0.4, 1e-12);
  const FloorFrame f = MakeFloorFrame(p);
  const Eigen::Vector3d top = cam.ToCamera(Eigen::Vector3d(0.7, -0.3, 0.12));
  EXPECT_NEAR(f.FromCamera(top).z(), 0.12, 1e-12);
  EXPECT_NEAR(f.FromCamera(xc).z(), 0, 1e-12);
  // Distances on the floor are preserved, and X points along the walk (yaw 10 deg).
  const Eigen::Vector3d a = f.FromCamera(cam.ToCamera(Eigen::Vector3d(1, 0, 0)));
  const Eigen::Vector3d b = f.FromCamera(cam.ToCamera(Eigen::Vector3d(2, 0, 0)));
  EXPECT_NEAR((b - a).norm(), 1, 1e-12);
  EXPECT_NEAR(std::atan2((b - a).y(), (b - a).x()), Deg2Rad(-10), 1e-12);
}

TEST(Geometry, BoxCornersAndExtent) {
  Box b{0.45, 0.0, 90.0, 0.0985, 0.0475, 0.1198};
  const auto c = b.Corners();
  EXPECT_NEAR(c[0].z(), 0, 1e-15);
  EXPECT_NEAR(c[4].z(), 0.1198, 1e-15);
  EXPECT_NEAR((c[1] - c[0]).norm(), 0.0985, 1e-12);
  EXPECT_NEAR((c[2] - c[1]).norm(), 0.0475, 1e-12);
  EXPECT_NEAR(b.ExtentAlongX(), 0.0475, 1e-12);  // turned 90 deg: width faces the walk
  EXPECT_DOUBLE_EQ(b.length(), 0.0985);
  EXPECT_DOUBLE_EQ(b.width(), 0.0475);
}

TEST(Geometry, FootprintOverlap) {
  Box a{0, 0, 0, 0.2, 0.1, 0.1};
  EXPECT_TRUE(FootprintsOverlap(a, Box{0.15, 0, 0, 0.2, 0.1, 0.1}));
  EXPECT_FALSE(FootprintsOverlap(a, Box{0.25, 0, 0, 0.2, 0.1, 0.1}));
  // Rotated 45 deg: the corner reaches 0.1 + 0.0707 in x.
  EXPECT_TRUE(FootprintsOverlap(a, Box{0.16, 0, 45, 0.1, 0.1, 0.1}));
  EXPECT_FALSE(FootprintsOverlap(a, Box{0.18, 0, 45, 0.1, 0.1, 0.1}));
}

TEST(Decision, StepHeightAndLength) {
  RobotSpec r;
  Decision d = Decide(r, 0.1198, 0.0985);
  EXPECT_TRUE(d.crossable);
  EXPECT_NEAR(d.step_height, 0.1398, 1e-12);
  EXPECT_NEAR(d.step_length, 0.0985 + 0.12 + 0.04, 1e-12);
  EXPECT_FALSE(Decide(r, 0.14, 0.05).crossable);  // too high with clearance
  EXPECT_FALSE(Decide(r, 0.05, 0.15).crossable);  // too long to stride over
}

}  // namespace geometry_test
}  // namespace
}  // namespace stepover
