// The disparity-space floor (floor_model.h) on exact and noisy synthetic disparities:
// the model's identities, the prior's covariance, and the MAP fit moving a wrong prior
// onto the true floor without being pulled by a box standing on it.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "pipeline/robust/floor_model.h"
#include "tests/pipeline/robust/robust_synthetic.h"

namespace stepover::pipeline {
namespace {
namespace floor_model_test {

using testing::SynthRig;

std::vector<FloorSample> Samples(const cv::Mat& d, double noise_px, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, noise_px);
  std::vector<FloorSample> s;
  for (int v = 0; v < d.rows; v += 4)
    for (int u = 0; u < d.cols; u += 4) {
      const float x = d.at<float>(v, u);
      if (std::isfinite(x)) s.push_back({float(u), float(v), float(x + n(rng))});
    }
  return s;
}

TEST(FloorModel, IdentitiesOfTheDisparityPlane) {
  const SynthRig rig(0.45, 25, 1.5);
  const FloorModel m = FloorModel::FromPlane(rig.floor, rig.calib);
  EXPECT_NEAR(m.CameraHeight(), 0.45, 1e-12);
  const Plane back = m.ToPlane();
  EXPECT_NEAR((back.n - rig.floor.n).norm(), 0, 1e-12);
  const cv::Mat d = rig.Disparity({{0.8, 0.0, 0.1, 0.1, 0.1}});
  // Floor pixels: the model's disparity is the ray-cast one, and their height is 0.
  EXPECT_NEAR(m.Disparity(100, 470), d.at<float>(470, 100), 1e-3);
  EXPECT_NEAR(m.Height(100, 470, d.at<float>(470, 100)), 0.0, 1e-5);
}

// The matching window of a believed floor: the first row is the horizon less the margin,
// and the search range reaches the top of the tallest obstacle allowed standing on the
// nearest floor in view.
TEST(FloorModel, MatchingWindowHoldsTheTallestObstacleInView) {
  const SynthRig rig(0.45, 10, 0);  // the horizon in view, near row 134
  const FloorModel m = FloorModel::FromPlane(rig.floor, rig.calib);
  const MatchingWindow w = MatchingWindowOf(m, 640, 480, 0.3, 1.0, 16);
  int horizon = 0;
  while (horizon < 480 && m.Disparity(0, horizon) <= 0) ++horizon;
  EXPECT_GT(horizon, 100);
  EXPECT_EQ(w.first_row, horizon - 16);
  EXPECT_NEAR(w.floor_disparity_bottom, m.Disparity(0, 479), 1e-9);
  // A 0.3 m box whose front foot is on the bottom row's floor.
  const double z_floor = m.fx_b / w.floor_disparity_bottom;
  const double z_top = z_floor - 0.3 * std::sin(10 * M_PI / 180);  // its top edge, nearer by h n.z
  EXPECT_GE(w.max_disparity, m.fx_b / z_top);
  EXPECT_LE(w.max_disparity, 1.05 * m.fx_b / z_top + 9);
  // The cap, and an obstacle taller than the camera: every row.
  EXPECT_EQ(MatchingWindowOf(m, 640, 480, 0.3, 0.05, 16).max_disparity, 32);
  EXPECT_EQ(MatchingWindowOf(m, 640, 480, 0.5, 1.0, 16).first_row, 0);
}

TEST(FloorModel, PriorCovarianceCarriesTheStatedSigmas) {
  const SynthRig rig(0.5, 30, 0);
  FloorModel m = FloorModel::FromPlane(rig.floor, rig.calib);
  FloorPriorSigmas s;
  s.height = 0.004, s.pitch_deg = 0.01, s.roll_deg = 0.01;
  m.cov = PriorCovariance(rig.floor, rig.calib, s);
  // sigma of h = fB / |theta|.
  const Eigen::Vector3d g = -m.CameraHeight() / m.theta.squaredNorm() * m.theta;
  EXPECT_NEAR(std::sqrt(g.dot(m.cov * g)), 0.004, 2e-5);
  // A pitch sigma moves far floor pixels more than near ones (in disparity, less).
  s.height = 1e-4, s.pitch_deg = 0.5;
  m.cov = PriorCovariance(rig.floor, rig.calib, s);
  EXPECT_GT(m.DisparitySigma(320, 470), 0.0);
}

TEST(FloorModel, MapFitMovesAWrongPriorOntoTheFloor) {
  const SynthRig truth(0.5, 30, 0.8);
  // A box on the floor (its pixels lie above the floor: outside the gate, or down-weighted).
  const cv::Mat d = truth.Disparity({{0.8, 0.0, 0.2, 0.2, 0.15}});
  const std::vector<FloorSample> samples = Samples(d, 0.15, 7);
  // The belief: 6 mm high and 0.6 deg / 0.5 deg off, with sigmas that cover that.
  const SynthRig belief(0.506, 30.6, 0.3);
  FloorModel prior = FloorModel::FromPlane(belief.floor, belief.calib);
  FloorPriorSigmas s;
  s.height = 0.005, s.pitch_deg = 0.5, s.roll_deg = 0.5;
  prior.cov = PriorCovariance(belief.floor, belief.calib, s);
  const FloorMapResult r = FitFloorMap(samples, prior, FloorMapOptions{});
  ASSERT_TRUE(r.fitted) << r.reason;
  EXPECT_NEAR(r.model.CameraHeight(), 0.5, 0.001);
  const double angle = std::acos(std::min(1.0, r.model.ToPlane().n.dot(truth.floor.n))) * 180 / 3.14159265358979;
  EXPECT_LT(angle, 0.05);
  EXPECT_NEAR(r.residual_sigma_px, 0.15, 0.03);
  EXPECT_LT(r.height_sigma, 0.001);  // the data, not the prior, sets it
  EXPECT_GT(r.inliers, 3000);  // of max_samples (6000), the box's and the far floor's outside
  // The fit's height error lies within a few of its own sigmas.
  EXPECT_LT(std::abs(r.model.CameraHeight() - 0.5), 4 * r.height_sigma + 1e-4);
}

TEST(FloorModel, TooFewFloorSamplesLeaveThePrior) {
  const SynthRig rig(0.5, 30, 0);
  FloorModel prior = FloorModel::FromPlane(rig.floor, rig.calib);
  prior.cov = PriorCovariance(rig.floor, rig.calib, FloorPriorSigmas{});
  std::vector<FloorSample> few = {{320, 400, 50}, {100, 450, 60}};
  const FloorMapResult r = FitFloorMap(few, prior, FloorMapOptions{});
  EXPECT_FALSE(r.fitted);
  EXPECT_NE(r.reason.find("the prior stands"), std::string::npos) << r.reason;
  EXPECT_NEAR(r.model.CameraHeight(), 0.5, 1e-12);
}

}  // namespace floor_model_test
}  // namespace
}  // namespace stepover::pipeline
