// The floor fitted from the images (issue 4.3): camera height within 2 mm of the
// truth, normal within 0.5 deg, and the reported difference from calib.yml's floor.
#include <cmath>

#include <gtest/gtest.h>

#include "tests/pipeline/robust_test_util.h"

namespace stepover::pipeline {
namespace {
namespace robust_floor_test {

TEST(RobustFloor, FittedFloorMatchesTruth) {
  const render::StereoPair pair = testing::Render(testing::LoadRepoScene("paper_box", 4));
  const double truth_height = pair.truth.at("camera_height").get<double>();
  const auto& fp = pair.truth.at("floor_plane_left");
  const Eigen::Vector3d truth_n(fp[0].get<double>(), fp[1].get<double>(), fp[2].get<double>());
  // Do not let the fit see calib.yml's floor: it must come from the images alone.
  StereoInput in = testing::InputFromPair(pair);
  in.calib.floor_plane.reset();
  in.calib.camera_height.reset();
  RobustOptions options;
  RobustDetails d;
  const Measurement m = MeasureRobust(in, options, &d);
  ASSERT_TRUE(d.floor.ok) << d.floor.reason;
  EXPECT_FALSE(d.floor_from_calib);
  EXPECT_NEAR(d.floor.camera_height, truth_height, 0.002);
  const double angle = Rad2Deg(std::acos(std::clamp(d.floor.plane.n.dot(truth_n.normalized()), -1.0, 1.0)));
  EXPECT_LT(angle, 0.5);
  EXPECT_NEAR(d.floor.pitch_deg, pair.truth.at("scene").at("camera").at("pitch").get<double>(), 0.5);
  EXPECT_GT(d.floor.inliers, 1000);
  // With calib.yml's floor present, the stage reports the differences.
  const Measurement m2 = MeasureRobust(testing::InputFromPair(pair), options, &d);
  const auto& f = m2.Stage("floor_fit")->figures;
  ASSERT_TRUE(f.contains("height_difference") && f.contains("normal_angle_deg"));
  EXPECT_LT(std::abs(f["height_difference"].get<double>()), 0.002);
  EXPECT_LT(f["normal_angle_deg"].get<double>(), 0.5);
  EXPECT_FALSE(m.obstacles.empty()) << m.reason;
}

// A floor plane through the left camera frame: camera `h` above it, pitched `pitch` down
// and rolled `roll` (deg). Points on it over [x0,x1] x [z0,z1] (camera x and depth).
Cloud FloorPatch(double h, double pitch, double roll, double x0, double x1, double z0, double z1, int n,
                 Eigen::Vector3d* normal) {
  const double p = Deg2Rad(pitch), r = Deg2Rad(roll);
  // Up in the camera frame: -y turned by pitch about x (towards -z) and by roll about z.
  Eigen::Vector3d up(0, -std::cos(p), -std::sin(p));
  up = Eigen::AngleAxisd(r, Eigen::Vector3d::UnitZ()) * up;
  *normal = up;
  Cloud c;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double x = x0 + (x1 - x0) * i / (n - 1), z = z0 + (z1 - z0) * j / (n - 1);
      // Solve up.(x, y, z) + h = 0 for y.
      const double y = -(h + up.x() * x + up.z() * z) / up.y();
      c.xyz.emplace_back(x, y, z);
      c.bgr.emplace_back(128, 128, 128);
    }
  return c;
}

StereoCalib RigWithFloor(double h, const Eigen::Vector3d& n) {
  StereoCalib calib = MakeParallelRig(640, 480, 600, 600, 319.5, 239.5, 0.06);
  calib.floor_plane = cv::Vec4d(n.x(), n.y(), n.z(), h);
  calib.camera_height = h;
  return calib;
}

TEST(RobustFloor, WellSpreadPatchIsFitted) {
  Eigen::Vector3d n;
  const Cloud c = FloorPatch(0.4, 30, 0, -0.2, 0.2, 0.4, 0.9, 30, &n);
  const FloorFitResult r = FitFloor(c, RigWithFloor(0.4, n), FloorFitOptions{});
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_NEAR(r.camera_height, 0.4, 1e-6);
  EXPECT_NEAR(r.pitch_deg, 30, 1e-4);
  EXPECT_GT(r.minor_spread, 0.1);
}

TEST(RobustFloor, CollinearPointsAreRefused) {
  // A 2 mm wide strip (a shadow edge on a textureless floor): the plane may turn about it.
  Eigen::Vector3d n;
  const Cloud c = FloorPatch(0.4, 30, 0, -0.15, 0.15, 0.5, 0.502, 30, &n);
  StereoCalib no_prior = MakeParallelRig(640, 480, 600, 600, 319.5, 239.5, 0.06);
  const FloorFitResult r = FitFloor(c, no_prior, FloorFitOptions{});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("collinear"), std::string::npos) << r.reason;
  EXPECT_LT(r.minor_spread, 0.001);
}

TEST(RobustFloor, FitFarFromCalibFloorIsRefused) {
  // The points lie on a plane rolled 25 deg against calib.yml's level floor.
  Eigen::Vector3d n_fit, n_calib;
  const Cloud c = FloorPatch(0.4, 30, 25, -0.2, 0.2, 0.4, 0.9, 30, &n_fit);
  FloorPatch(0.4, 30, 0, 0, 1, 0, 1, 2, &n_calib);
  const FloorFitResult r = FitFloor(c, RigWithFloor(0.4, n_calib), FloorFitOptions{});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("from calib.yml"), std::string::npos) << r.reason;
  ASSERT_TRUE(r.normal_angle_deg.has_value());
  EXPECT_NEAR(*r.normal_angle_deg, Rad2Deg(std::acos(n_fit.dot(n_calib))), 0.01);  // 21.6 deg
  EXPECT_GT(*r.normal_angle_deg, 20);
  // Within the tolerance (12 deg), the fit stands and reports the difference.
  const Cloud c8 = FloorPatch(0.4, 30, 10, -0.2, 0.2, 0.4, 0.9, 30, &n_fit);
  const FloorFitResult r8 = FitFloor(c8, RigWithFloor(0.4, n_calib), FloorFitOptions{});
  EXPECT_TRUE(r8.ok) << r8.reason;
  EXPECT_NEAR(*r8.normal_angle_deg, Rad2Deg(std::acos(n_fit.dot(n_calib))), 0.01);  // 8.7 deg
}

// small_box_near with its floor's texture taken off: the untextured floor around the near
// box gives SGBM only the box's foot and its shadow edge; RANSAC fits a plane 28 deg off.
// The fit is refused against calib.yml's floor and the box measured on that floor. (The
// scene's own weakly textured floor did this with the renderer before issue 10; with its
// noise realisation the fit is 2 deg off and stands, so the floor is made untextured here.)
// This needs the segmentation's ROI (geometric_roi off): over every row below the horizon
// the far floor's texture-free edges still give RANSAC a plane that stands, and the box
// is measured on it (the second test).
TEST(RobustFloor, ImplausibleFitFallsBackToCalibFloor) {
  render::Scene scene = testing::LoadRepoScene("small_box_near", 2);
  scene.floor.material.texture.contrast = 0.0;
  const render::StereoPair pair = testing::Render(scene);
  RobustDetails d;
  RobustOptions o;
  o.geometric_roi = false;
  const Measurement m = MeasureRobust(testing::InputFromPair(pair), o, &d);
  EXPECT_FALSE(d.floor.ok);
  EXPECT_TRUE(d.floor_from_calib);
  ASSERT_FALSE(m.obstacles.empty()) << m.reason;
  const testing::TruthBox t = testing::TruthOf(pair);
  EXPECT_NEAR(m.obstacles[0].height, t.height, 0.003);
  EXPECT_NEAR(m.obstacles[0].length, t.length, 0.004);
  EXPECT_NEAR(m.obstacles[0].width, t.width, 0.004);
  // calib.yml's floor (exact here, believed to the default 5 mm and 0.5 deg) is updated
  // by the cloud's points near it (the box's foot and its shadow edge, on this floor), and
  // stays within a millimetre and half its tilt sigma; its sigma under the box is under
  // half the belief's there.
  EXPECT_EQ(m.Stage("floor_fit")->figures.at("source").get<std::string>(), "calib_updated");
  EXPECT_TRUE(d.prior_floor.applied) << d.prior_floor.reason;
  EXPECT_LT(std::abs(d.prior_floor.height_shift), 0.001);
  EXPECT_LT(d.prior_floor.tilt_shift_deg, 0.25);
  ASSERT_FALSE(d.cluster.points.empty());
  const Eigen::Vector3d at = d.frame.ToCamera(d.cluster.points[0]);
  const double believed = std::hypot(o.prior_height_sigma, at.norm() * Deg2Rad(o.prior_tilt_sigma_deg));
  EXPECT_LT(d.prior_floor.HeightSigmaAt(at), 0.5 * believed);
  // Without the update, calib.yml's floor as it stands.
  o.prior_floor_update = false;
  RobustDetails d0;
  const Measurement m0 = MeasureRobust(testing::InputFromPair(pair), o, &d0);
  EXPECT_EQ(m0.Stage("floor_fit")->figures.at("source").get<std::string>(), "calib");
  EXPECT_FALSE(d0.prior_floor.applied);
}

TEST(RobustFloor, UntexturedFloorMeasuredOverTheFullFrame) {
  render::Scene scene = testing::LoadRepoScene("small_box_near", 2);
  scene.floor.material.texture.contrast = 0.0;
  const render::StereoPair pair = testing::Render(scene);
  RobustDetails d;
  const Measurement m = MeasureRobust(testing::InputFromPair(pair), RobustOptions{}, &d);
  EXPECT_TRUE(d.roi_from_prior);
  EXPECT_EQ(d.roi.width, pair.left.cols);
  ASSERT_FALSE(m.obstacles.empty()) << m.reason;
  const testing::TruthBox t = testing::TruthOf(pair);
  EXPECT_NEAR(m.obstacles[0].height, t.height, 0.003);
  EXPECT_NEAR(m.obstacles[0].length, t.length, 0.004);
  EXPECT_NEAR(m.obstacles[0].width, t.width, 0.004);
}

// small_box_near as shipped: its floor's noise texture is smooth at the pixel scale (SGBM's
// disparities on it are 1-2 px off in bands) and the refinement keeps its few textured
// patches and the box. RANSAC then takes a floor 39 mm above calib.yml's. calib.yml states
// no sigmas, so the fit is held to RobustOptions' prior ones (4 x 5 mm, at least 1 cm):
// refused, the box is measured on calib.yml's floor. Before, the fit stood within the
// fixed 6 cm tolerance, nothing stood above it, and the unrefined fallback's region took in
// the near floor (length +108 mm).
TEST(RobustFloor, WeaklyTexturedFloorHeldToThePrior) {
  const render::StereoPair pair = testing::Render(testing::LoadRepoScene("small_box_near", 2));
  RobustDetails d;
  const Measurement m = MeasureRobust(testing::InputFromPair(pair), RobustOptions{}, &d);
  ASSERT_FALSE(m.obstacles.empty()) << m.reason;
  EXPECT_TRUE(d.floor_from_calib) << d.floor.reason;
  EXPECT_EQ(m.Stage("refined_attempt"), nullptr);
  const testing::TruthBox t = testing::TruthOf(pair);
  EXPECT_NEAR(m.obstacles[0].height, t.height, 0.003);
  EXPECT_NEAR(m.obstacles[0].length, t.length, 0.003);
  EXPECT_NEAR(m.obstacles[0].width, t.width, 0.003);
}

}  // namespace robust_floor_test
}  // namespace
}  // namespace stepover::pipeline
