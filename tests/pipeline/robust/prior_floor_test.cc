// calib.yml's floor updated by the cloud (prior_floor.h): a wrong belief moves onto the
// floor the points show, a box's foot in the gate does not pull it, the posterior's sigma
// shrinks from the prior's, and points that make no plane, or too few, leave the belief.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "core/geometry.h"
#include "pipeline/robust/prior_floor.h"

namespace stepover::pipeline {
namespace {

// A floor 0.5 m below a camera pitched 30 deg down (camera frame: y down, z ahead).
Plane TrueFloor() {
  const double p = Deg2Rad(30.0);
  return {Eigen::Vector3d(0, -std::cos(p), -std::sin(p)), 0.5};
}

// The prior turned by `tilt_deg` about the camera's x axis and raised by `dh` (m).
Plane Believed(double tilt_deg, double dh) {
  const double p = Deg2Rad(30.0 + tilt_deg);
  return {Eigen::Vector3d(0, -std::cos(p), -std::sin(p)), 0.5 + dh};
}

// Points on `floor` seen in a 1.2 x 1.0 m patch ahead, with depth noise along the ray.
std::vector<Eigen::Vector3d> FloorPoints(const Plane& floor, int n, double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.5, 0.5), v(-0.25, 0.35);
  std::normal_distribution<double> e(0, noise);
  std::vector<Eigen::Vector3d> pts;
  while (static_cast<int>(pts.size()) < n) {
    const Eigen::Vector3d ray = Eigen::Vector3d(u(rng), v(rng), 1.0).normalized();
    const double den = floor.n.dot(ray);
    if (den >= -1e-3) continue;
    const double t = -floor.d / den;
    if (t > 2.5) continue;
    pts.push_back((t + e(rng)) * ray);
  }
  return pts;
}

TEST(PriorFloor, AWrongBeliefMovesOntoTheFloorAndNotOntoABoxFoot) {
  const Plane truth = TrueFloor();
  const Plane prior = Believed(0.8, 0.008);  // 8 mm and 0.8 deg off: a "poor" belief
  std::vector<Eigen::Vector3d> pts = FloorPoints(truth, 3000, 0.002, 1);
  // A box's two lowest centimetres: 600 points 0-20 mm above the floor, over 20 x 20 cm of it.
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> h(0.0, 0.02), s(-0.1, 0.1);
  const Eigen::Vector3d foot = FloorPoints(truth, 1, 0.0, 3)[0];
  const Eigen::Vector3d a = (Eigen::Vector3d::UnitX() - truth.n * truth.n.x()).normalized(), b = truth.n.cross(a);
  for (int i = 0; i < 600; ++i) pts.push_back(foot + s(rng) * a + s(rng) * b + h(rng) * truth.n);
  for (size_t i = pts.size() - 600; i < pts.size(); ++i) ASSERT_NEAR(truth.SignedDistance(pts[i]), 0.01, 0.0101);
  const PriorFloorResult r = RefineFloorWithPrior(pts, prior, 0.01, Deg2Rad(1.0), 48.0, 9.0, PriorFloorOptions());
  ASSERT_TRUE(r.applied) << r.reason;
  EXPECT_NEAR(r.plane.d, truth.d, 0.001);
  EXPECT_LT(std::acos(std::min(1.0, r.plane.n.dot(truth.n))), Deg2Rad(0.1));
  // At the foot the posterior is within a millimetre, and its sigma far under the prior's 10 mm.
  EXPECT_NEAR(r.plane.SignedDistance(foot), 0.0, 0.001);
  EXPECT_LT(r.HeightSigmaAt(foot), 0.001);
  EXPECT_NEAR(r.height_shift, truth.d - prior.d, 0.001);
}

TEST(PriorFloor, PointsThatMakeNoPlaneLeaveTheBelief) {
  const Plane prior = Believed(0.0, 0.0);
  // Uniform in the gate: matches scattered over a textureless floor.
  std::mt19937 rng(4);
  std::vector<Eigen::Vector3d> pts = FloorPoints(prior, 2000, 0.0, 5);
  std::uniform_real_distribution<double> off(-0.08, 0.08);  // fills the gate (about 45 mm)
  for (auto& p : pts) p += off(rng) * prior.n;
  const PriorFloorResult r = RefineFloorWithPrior(pts, prior, 0.01, Deg2Rad(1.0), 48.0, 9.0, PriorFloorOptions());
  EXPECT_FALSE(r.applied);
  EXPECT_NE(r.reason.find("do not make a plane"), std::string::npos) << r.reason;
  EXPECT_DOUBLE_EQ(r.plane.d, prior.d);
  EXPECT_NEAR(r.covariance(2, 2), 1e-4, 1e-12);  // the prior's own 10 mm
}

TEST(PriorFloor, PointsScatteredLikeMismatchesLeaveTheBelief) {
  // A floor 5 mm off a poor belief, its points' heights scattered by 25 mm: within the gate
  // (about 60 mm at 1 m) they still make a plane, but at about 8 times the noise that 0.25 px
  // of disparity gives a floor point here, 2 px of disparity, over the 1.5 px allowed.
  // Allowed 3 px, it updates.
  const Plane truth = TrueFloor();
  const Plane prior = Believed(0.0, 0.005);
  std::vector<Eigen::Vector3d> pts = FloorPoints(truth, 2000, 0.0, 8);
  std::mt19937 rng(9);
  std::normal_distribution<double> off(0.0, 0.025);
  for (auto& p : pts) p += off(rng) * truth.n;
  const PriorFloorResult r = RefineFloorWithPrior(pts, prior, 0.01, Deg2Rad(1.0), 48.0, 9.0, PriorFloorOptions());
  EXPECT_FALSE(r.applied);
  EXPECT_NE(r.reason.find("scatter like mismatches"), std::string::npos) << r.reason;
  EXPECT_DOUBLE_EQ(r.plane.d, prior.d);
  PriorFloorOptions lax;
  lax.max_noise_px = 3.0;
  const PriorFloorResult u = RefineFloorWithPrior(pts, prior, 0.01, Deg2Rad(1.0), 48.0, 9.0, lax);
  EXPECT_TRUE(u.applied) << u.reason;
}

TEST(PriorFloor, TooFewPointsLeaveTheBelief) {
  const Plane prior = Believed(0.5, 0.005);
  const PriorFloorResult r =
      RefineFloorWithPrior(FloorPoints(TrueFloor(), 10, 0.001, 6), prior, 0.01, Deg2Rad(1.0), 48.0, 9.0, PriorFloorOptions());
  EXPECT_FALSE(r.applied);
  EXPECT_EQ(r.gated, 10);
  EXPECT_DOUBLE_EQ(r.plane.d, prior.d);
}

TEST(PriorFloor, ABeliefHoldsToItsStatedSigmas) {
  // The points' floor is 5 mm and 0.5 deg from the belief. Stated nearly exact (0.1 mm,
  // 0.01 deg), the belief barely moves; stated to 1 cm and 1 deg, it moves onto the points.
  const Plane truth = TrueFloor();
  const Plane prior = Believed(0.5, 0.005);
  const std::vector<Eigen::Vector3d> pts = FloorPoints(truth, 1000, 0.003, 7);
  const PriorFloorResult exact = RefineFloorWithPrior(pts, prior, 1e-4, Deg2Rad(0.01), 48.0, 9.0, PriorFloorOptions());
  ASSERT_TRUE(exact.applied) << exact.reason;
  EXPECT_LT(std::abs(exact.height_shift), 5e-4);
  EXPECT_LT(exact.tilt_shift_deg, 0.03);
  const PriorFloorResult loose = RefineFloorWithPrior(pts, prior, 0.01, Deg2Rad(1.0), 48.0, 9.0, PriorFloorOptions());
  ASSERT_TRUE(loose.applied) << loose.reason;
  EXPECT_NEAR(loose.plane.d, truth.d, 0.001);
  EXPECT_NEAR(loose.tilt_shift_deg, 0.5, 0.1);
}

}  // namespace
}  // namespace stepover::pipeline
