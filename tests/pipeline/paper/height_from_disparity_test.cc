// Stage 4 (eqs. 5-8) on synthetic input, no rendering: the floor's disparity of a known
// rig, and the height of a box's front face whose mask and disparity are ray cast here
// through a pitched camera; every top-edge point's PH must equal its true height.
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/calib.h"
#include "core/geometry.h"
#include "pipeline/paper/height_from_disparity.h"

namespace stepover::pipeline {
namespace {
namespace height_from_disparity_test {

constexpr double kF = 600, kB = 0.06, kCx = 319.5, kCy = 239.5;

// A rig `height` m above the floor, pitched down by `pitch` degrees.
StereoCalib PitchedRig(double height, double pitch, Pose* pose) {
  StereoCalib c = MakeParallelRig(640, 480, kF, kF, kCx, kCy, kB);
  pose->R = CameraRotation(0, pitch, 0);
  pose->t = Eigen::Vector3d(0, 0, height);
  const Plane p = FloorInCamera(*pose);
  c.floor_plane = cv::Vec4d(p.n.x(), p.n.y(), p.n.z(), p.d);
  c.camera_height = height;
  return c;
}

// The front face (world X = x0, |Y| <= w/2, 0 <= Z <= h) seen through each pixel: the
// mask, the disparity f B / Z_camera there, and the world point.
struct Face {
  cv::Mat mask, disparity;
  std::vector<Eigen::Vector3d> world;  // per pixel (row-major), NaN where the ray misses
};
Face CastFrontFace(const Pose& cam, double x0, double w, double h) {
  Face f;
  f.mask = cv::Mat::zeros(480, 640, CV_8U);
  f.disparity = cv::Mat(480, 640, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  f.world.assign(480 * 640, Eigen::Vector3d::Constant(NAN));
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const Eigen::Vector3d dir_cam((u - kCx) / kF, (v - kCy) / kF, 1.0), dir = cam.R * dir_cam;
      if (dir.x() <= 0) continue;
      const double t = (x0 - cam.t.x()) / dir.x();  // camera z of the hit (dir_cam.z = 1)
      const Eigen::Vector3d X = cam.t + t * dir;
      if (std::abs(X.y()) > w / 2 || X.z() < 0 || X.z() > h) continue;
      f.mask.at<uchar>(v, u) = 255;
      f.disparity.at<float>(v, u) = static_cast<float>(kF * kB / t);
      f.world[v * 640 + u] = X;
    }
  return f;
}

TEST(FloorDisparity, ParallelRigIsLinearInTheRow) {
  Pose cam;
  const StereoCalib c = PitchedRig(0.40, 0.0, &cam);
  // Level camera at height Hc: the floor at row v is at depth Z = Hc f / (v - cy), so
  // d = f B / Z = B (v - cy) / Hc, and nothing at or above the horizon.
  for (double v : {260.0, 300.0, 479.0})
    EXPECT_NEAR(FloorDisparity(c, 100, v), kB * (v - kCy) / 0.40, 1e-9) << v;
  EXPECT_EQ(FloorDisparity(c, 100, kCy), 0.0);
  EXPECT_EQ(FloorDisparity(c, 100, 100), 0.0);
}

TEST(FloorDisparity, PitchedRigMatchesTheRayCast) {
  Pose cam;
  const StereoCalib c = PitchedRig(0.40, 30.0, &cam);
  for (const cv::Point2d px : {cv::Point2d(50, 300), cv::Point2d(320, 240), cv::Point2d(600, 470)}) {
    const Eigen::Vector3d dir = cam.R * Eigen::Vector3d((px.x - kCx) / kF, (px.y - kCy) / kF, 1.0);
    const double t = -cam.t.z() / dir.z();  // where the ray meets Z = 0; camera z = t
    EXPECT_NEAR(FloorDisparity(c, px.x, px.y), kF * kB / t, 1e-9) << px;
  }
}

TEST(EstimateHeight, EveryTopEdgePointAtItsTrueHeight) {
  Pose cam;
  const StereoCalib c = PitchedRig(0.40, 30.0, &cam);
  const double box_h = 0.1198;
  const Face face = CastFrontFace(cam, 0.40, 0.10, box_h);
  ASSERT_GT(cv::countNonZero(face.mask), 1000);
  const HeightResult r = EstimateHeight(face.mask, face.disparity, c, HeightOptions{});
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_DOUBLE_EQ(r.camera_height, 0.40);
  EXPECT_GT(r.points, 50);
  ASSERT_EQ(r.edge_pixels.size(), r.heights.size());
  double lowest = 1e9;
  for (size_t i = 0; i < r.heights.size(); ++i) {
    const cv::Point p(r.edge_pixels[i]);
    const Eigen::Vector3d& X = face.world[p.y * 640 + p.x];
    ASSERT_TRUE(X.allFinite());
    // PH = Hc (1 - dF / dP) is exact for a point of the face: its world height. (The
    // disparity is stored as float: 1e-6 m.)
    EXPECT_NEAR(r.heights[i], X.z(), 1e-6) << p;
    lowest = std::min(lowest, X.z());
  }
  // The points sit edge_offset rows below the silhouette's top: just under the box's top.
  EXPECT_LT(r.height, box_h);
  EXPECT_GT(r.height, box_h - 0.004);
  // A level top edge in a camera without roll: every P on the same row at the same height.
  EXPECT_NEAR(r.height, lowest, 1e-6);
  EXPECT_LT(r.spread, 1e-3);
  // dP = f B / Z at the top edge: Z = 0.40 cos 30 + (0.40 - 0.12) sin 30 along the optical axis.
  EXPECT_NEAR(r.median_dP, kF * kB / (0.40 * std::cos(Deg2Rad(30.0)) + 0.28 * std::sin(Deg2Rad(30.0))), 0.5);
}

TEST(EstimateHeight, MedianIgnoresAWrongColumnAndTrimmedMeanAgrees) {
  Pose cam;
  const StereoCalib c = PitchedRig(0.40, 30.0, &cam);
  Face face = CastFrontFace(cam, 0.40, 0.10, 0.10);
  const HeightResult clean = EstimateHeight(face.mask, face.disparity, c, HeightOptions{});
  ASSERT_TRUE(clean.ok);
  // One column's disparity doubled (a mismatch): its PH is far off, the median is not.
  const cv::Rect bb = cv::boundingRect(face.mask);
  const int col = bb.x + bb.width / 2;
  for (int v = 0; v < 480; ++v) face.disparity.at<float>(v, col) *= 2.0f;
  const HeightResult r = EstimateHeight(face.mask, face.disparity, c, HeightOptions{});
  ASSERT_TRUE(r.ok);
  EXPECT_NEAR(r.height, clean.height, 2e-5);
  HeightOptions trimmed;
  trimmed.aggregate = HeightOptions::Aggregate::kTrimmedMean;
  EXPECT_NEAR(EstimateHeight(face.mask, face.disparity, c, trimmed).height, clean.height, 2e-4);
}

TEST(EstimateHeight, RefusesWithoutFloorOrPoints) {
  Pose cam;
  StereoCalib c = PitchedRig(0.40, 30.0, &cam);
  const Face face = CastFrontFace(cam, 0.40, 0.10, 0.10);
  StereoCalib no_floor = c;
  no_floor.floor_plane.reset();
  const HeightResult a = EstimateHeight(face.mask, face.disparity, no_floor, HeightOptions{});
  EXPECT_FALSE(a.ok);
  EXPECT_NE(a.reason.find("floor_plane"), std::string::npos) << a.reason;
  // No disparity anywhere: no top-edge point.
  const cv::Mat none(480, 640, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  const HeightResult b = EstimateHeight(face.mask, none, c, HeightOptions{});
  EXPECT_FALSE(b.ok);
  EXPECT_EQ(b.points, 0);
  EXPECT_NE(b.reason.find("only 0 top-edge points"), std::string::npos) << b.reason;
}

}  // namespace height_from_disparity_test
}  // namespace
}  // namespace stepover::pipeline
