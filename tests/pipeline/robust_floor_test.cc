// The floor fitted from the images (issue 4.3): camera height within 2 mm of the
// truth, normal within 0.5 deg, and the reported difference from calib.yml's floor.
#include <cmath>

#include <gtest/gtest.h>

#include "tests/pipeline/robust_test_util.h"

namespace stepover::pipeline {
namespace {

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

}  // namespace
}  // namespace stepover::pipeline
