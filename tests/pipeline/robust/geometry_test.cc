// The geometry method's stages end to end on rendered pairs, with the ground truth's
// disparity given as the matcher's (GeometryOptions::precomputed_disparity): the floor
// from a wrong prior, the region above it, its hull and the box moved onto the image
// edges of both views measure every dimension to well under a millimetre. (What SGBM's
// disparities on weakly textured surfaces do to it is measured by bench/robust_vs_paper
// --methods geometry, not asserted here.)
#include <cmath>

#include <gtest/gtest.h>

#include "pipeline/robust/geometry_method.h"
#include "tests/pipeline/robust_test_util.h"

namespace stepover::pipeline {
namespace {
namespace geometry_test {

TEST(Geometry, ExactDisparityGivesSubMillimetreBoxes) {
  for (const char* name : {"paper_box", "dim_light", "small_box_near"}) {
    const render::StereoPair pair = testing::Render(testing::LoadRepoScene(name, 2));
    GeometryOptions o;
    o.precomputed_disparity = pair.disp0.clone();
    GeometryDetails d;
    const Measurement m = MeasureGeometry(testing::InputFromPair(pair), o, &d);
    ASSERT_EQ(m.obstacles.size(), 1u) << name << ": " << m.reason;
    EXPECT_EQ(m.method, "geometry");
    const testing::TruthBox t = testing::TruthOf(pair);
    const Obstacle& ob = m.obstacles[0];
    EXPECT_NEAR(ob.length, t.length, 0.001) << name;
    EXPECT_NEAR(ob.width, t.width, 0.001) << name;
    EXPECT_NEAR(ob.height, t.height, 0.001) << name;
    EXPECT_GE(d.box.edge_rounds, 1) << name;
    EXPECT_LT(d.box.edge_rms_px, 0.5) << name;
    for (const char* s : {"disparity", "floor", "obstacle", "point_cloud", "box_fit", "decision"})
      EXPECT_NE(m.Stage(s), nullptr) << name << " " << s;
  }
}

TEST(Geometry, FloorFromAWrongPriorAndWithout) {
  const render::StereoPair pair = testing::Render(testing::LoadRepoScene("paper_box", 2));
  const double truth_height = pair.truth.at("camera_height").get<double>();
  const auto& fp = pair.truth.at("floor_plane_left");
  const Eigen::Vector3d truth_n =
      Eigen::Vector3d(fp[0].get<double>(), fp[1].get<double>(), fp[2].get<double>()).normalized();
  auto angle_deg = [&](const Plane& p) { return Rad2Deg(std::acos(std::clamp(p.n.dot(truth_n), -1.0, 1.0))); };
  StereoInput in = testing::InputFromPair(pair);
  // calib.yml's belief: 5 mm high and pitched 0.4 deg off, within the sigmas it states.
  const Eigen::Vector3d n_wrong = Eigen::AngleAxisd(Deg2Rad(0.4), Eigen::Vector3d::UnitX()) * truth_n;
  in.calib.floor_plane = cv::Vec4d(n_wrong.x(), n_wrong.y(), n_wrong.z(), truth_height + 0.005);
  in.calib.camera_height = truth_height + 0.005;
  in.calib.camera_height_sigma = 0.006, in.calib.pitch_sigma = 0.5, in.calib.roll_sigma = 0.5;
  GeometryOptions o;
  o.precomputed_disparity = pair.disp0.clone();
  GeometryDetails d;
  const Measurement m = MeasureGeometry(in, o, &d);
  EXPECT_EQ(d.floor_source, "fitted");
  EXPECT_NEAR(d.floor.CameraHeight(), truth_height, 0.0005);
  EXPECT_LT(angle_deg(d.floor.ToPlane()), 0.05);
  EXPECT_NEAR(d.floor_map.height_change, -0.005, 0.0005);
  EXPECT_FALSE(m.obstacles.empty()) << m.reason;
  // No prior: PCL's RANSAC plane starts the same fit.
  in.calib.floor_plane.reset();
  in.calib.camera_height.reset();
  GeometryDetails d2;
  const Measurement m2 = MeasureGeometry(in, o, &d2);
  EXPECT_EQ(d2.floor_source, "ransac");
  EXPECT_NEAR(d2.floor.CameraHeight(), truth_height, 0.0005);
  EXPECT_LT(angle_deg(d2.floor.ToPlane()), 0.05);
  EXPECT_FALSE(m2.obstacles.empty()) << m2.reason;
}

}  // namespace geometry_test
}  // namespace
}  // namespace stepover::pipeline
