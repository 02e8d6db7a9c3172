// Stage 6 (sec. IV.C) on synthetic input, no rendering: points sampled on a known yawed
// box, seen from a pitched rig; the extents, their ratio, the scale by PH, the footprint
// and the refusals.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "core/calib.h"
#include "core/geometry.h"
#include "pipeline/paper/extents.h"

namespace stepover::pipeline {
namespace {
namespace extents_test {

constexpr double kL = 0.0985, kW = 0.0475, kH = 0.1198;

struct Scene {
  StereoCalib calib;
  Pose cam;
  Box box{0.45, 0.0, 20.0, kL, kW, kH};
};

Scene MakeScene() {
  Scene s;
  s.calib = MakeParallelRig(640, 480, 600, 600, 319.5, 239.5, 0.06);
  s.cam.R = CameraRotation(0, 30, 0);
  s.cam.t = Eigen::Vector3d(0, 0, 0.40);
  const Plane p = FloorInCamera(s.cam);
  s.calib.floor_plane = cv::Vec4d(p.n.x(), p.n.y(), p.n.z(), p.d);
  return s;
}

// A grid of points (step `h` m) on the box's top face and its four sides, in the left
// camera frame.
std::vector<Eigen::Vector3d> SampleBox(const Scene& s, double h, bool sides = true) {
  std::vector<Eigen::Vector3d> out;
  const Box& b = s.box;
  const double c = std::cos(Deg2Rad(b.yaw_deg)), sn = std::sin(Deg2Rad(b.yaw_deg));
  auto put = [&](double lx, double ly, double z) {
    const Eigen::Vector3d w(b.cx + c * lx - sn * ly, b.cy + sn * lx + c * ly, z);
    out.push_back(s.cam.ToCamera(w));
  };
  const int nx = static_cast<int>(std::round(b.size_x / h)), ny = static_cast<int>(std::round(b.size_y / h));
  const int nz = static_cast<int>(std::round(b.size_z / h));
  for (int i = 0; i <= nx; ++i)
    for (int j = 0; j <= ny; ++j) put(-b.size_x / 2 + i * b.size_x / nx, -b.size_y / 2 + j * b.size_y / ny, b.size_z);
  if (!sides) return out;
  for (int k = 0; k < nz; ++k) {
    const double z = k * b.size_z / nz;
    for (int i = 0; i <= nx; ++i) {
      const double lx = -b.size_x / 2 + i * b.size_x / nx;
      put(lx, -b.size_y / 2, z), put(lx, b.size_y / 2, z);
    }
    for (int j = 0; j <= ny; ++j) {
      const double ly = -b.size_y / 2 + j * b.size_y / ny;
      put(-b.size_x / 2, ly, z), put(b.size_x / 2, ly, z);
    }
  }
  return out;
}

ExtentsOptions Untrimmed() {
  ExtentsOptions o;
  o.trim_fraction = 0;  // the paper's Xmax - Xmin
  return o;
}

TEST(MeasureExtents, KnownBoxExactly) {
  const Scene s = MakeScene();
  const std::vector<Eigen::Vector3d> pts = SampleBox(s, 0.002);
  const ExtentsResult e = MeasureExtents(pts, kH, s.calib, Untrimmed());
  ASSERT_TRUE(e.ok) << e.reason;
  EXPECT_EQ(e.points_in, static_cast<int>(pts.size()));
  EXPECT_EQ(e.points_used, e.points_in);
  // The footprint search finds the box's yaw (a multiple of its 0.5 deg step): LX, LY
  // along the box's own axes, LZ its height.
  EXPECT_NEAR(e.yaw_deg, 20.0, 1e-9);
  EXPECT_NEAR(e.LX, kL, 1e-9);
  EXPECT_NEAR(e.LY, kW, 1e-9);
  EXPECT_NEAR(e.LZ, kH, 1e-9);
  EXPECT_NEAR(e.ratio[0], kL / kH, 1e-9);
  EXPECT_NEAR(e.ratio[1], kW / kH, 1e-9);
  EXPECT_TRUE(e.scaled_by_height);
  EXPECT_NEAR(e.length, kL, 1e-9);
  EXPECT_NEAR(e.width, kW, 1e-9);
  EXPECT_DOUBLE_EQ(e.height, kH);
  // The footprint is the box's: nearest corner ahead and extent along the walk.
  double xmin = 1e9, xmax = -1e9;
  const auto corners = s.box.Corners();
  for (int k = 0; k < 4; ++k) xmin = std::min(xmin, corners[k].x()), xmax = std::max(xmax, corners[k].x());
  EXPECT_NEAR(e.distance, xmin, 1e-9);
  EXPECT_NEAR(e.extent_along_walk, xmax - xmin, 1e-9);
  for (const auto& c : e.footprint) EXPECT_DOUBLE_EQ(c.z(), 0.0);
}

TEST(MeasureExtents, ScaledByTheHeightAsThePaperDoes) {
  const Scene s = MakeScene();
  const std::vector<Eigen::Vector3d> pts = SampleBox(s, 0.002);
  // The ratio times PH: a PH 10 % high makes length and width 10 % long ...
  const ExtentsResult e = MeasureExtents(pts, 1.1 * kH, s.calib, Untrimmed());
  ASSERT_TRUE(e.ok) << e.reason;
  EXPECT_NEAR(e.length, 1.1 * kL, 1e-9);
  EXPECT_NEAR(e.width, 1.1 * kW, 1e-9);
  EXPECT_DOUBLE_EQ(e.height, 1.1 * kH);
  // ... while the metric extents ignore it.
  ExtentsOptions metric = Untrimmed();
  metric.scale_by_height = false;
  const ExtentsResult m = MeasureExtents(pts, 1.1 * kH, s.calib, metric);
  ASSERT_TRUE(m.ok) << m.reason;
  EXPECT_FALSE(m.scaled_by_height);
  EXPECT_NEAR(m.length, kL, 1e-9);
  EXPECT_NEAR(m.width, kW, 1e-9);
}

TEST(MeasureExtents, StrayPointsAlongTheLineOfSightAreDropped) {
  const Scene s = MakeScene();
  std::vector<Eigen::Vector3d> pts = SampleBox(s, 0.002);
  const size_t n = pts.size();
  // 0.5 % of the points 0.3 m behind the box (a window that matched the floor behind).
  for (size_t i = 0; i < n / 200; ++i) pts.push_back(s.cam.ToCamera(Eigen::Vector3d(0.75, 0.001 * i, 0.08)));
  const ExtentsResult e = MeasureExtents(pts, kH, s.calib, Untrimmed());
  ASSERT_TRUE(e.ok) << e.reason;
  EXPECT_EQ(e.points_used, static_cast<int>(n));
  EXPECT_NEAR(e.length, kL, 1e-9);
  EXPECT_NEAR(e.width, kW, 1e-9);
}

TEST(MeasureExtents, Refusals) {
  const Scene s = MakeScene();
  StereoCalib no_floor = s.calib;
  no_floor.floor_plane.reset();
  const std::vector<Eigen::Vector3d> all = SampleBox(s, 0.002);
  EXPECT_NE(MeasureExtents(all, kH, no_floor, Untrimmed()).reason.find("floor_plane"), std::string::npos);
  const std::vector<Eigen::Vector3d> few(all.begin(), all.begin() + 10);
  const ExtentsResult a = MeasureExtents(few, kH, s.calib, Untrimmed());
  EXPECT_FALSE(a.ok);
  EXPECT_NE(a.reason.find("only 10 obstacle points"), std::string::npos) << a.reason;
  const ExtentsResult flat = MeasureExtents(SampleBox(s, 0.002, false), kH, s.calib, Untrimmed());
  EXPECT_FALSE(flat.ok);
  EXPECT_NE(flat.reason.find("no vertical extent"), std::string::npos) << flat.reason;
}

}  // namespace extents_test
}  // namespace
}  // namespace stepover::pipeline
