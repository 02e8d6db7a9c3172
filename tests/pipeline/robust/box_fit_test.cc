// The robust box fit on synthetic points, no rendering: the faces of a known yawed box
// that the left camera sees, sampled on a grid (exact, then with 1 mm noise along their
// normals), in the floor frame. The fit must return the box, with a 1-sigma that covers
// its error.
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "core/geometry.h"
#include "pipeline/robust/box_fit.h"

namespace stepover::pipeline {
namespace {
namespace box_fit_test {

const Box kTruth{0.45, 0.02, 20.0, 0.0985, 0.0475, 0.1198};

BoxFitContext Cameras() {
  BoxFitContext ctx;
  ctx.left_center = Eigen::Vector3d(0, 0, 0.40);
  ctx.right_center = Eigen::Vector3d(0, -0.06, 0.40);  // the right camera: 6 cm along its x (floor -Y)
  ctx.focal = 600;
  ctx.baseline = 0.06;
  return ctx;
}

// The box's faces that face the left camera (top, and the sides whose outward normal
// points towards it), on a `step` grid, each point moved by N(0, noise) along its normal.
std::vector<Eigen::Vector3d> VisibleFaces(const Box& b, const Eigen::Vector3d& eye, double step, double noise,
                                          unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise);
  const double c = std::cos(Deg2Rad(b.yaw_deg)), s = std::sin(Deg2Rad(b.yaw_deg));
  const Eigen::Vector3d ax(c, s, 0), ay(-s, c, 0), az(0, 0, 1), ctr(b.cx, b.cy, 0);
  struct Face {
    Eigen::Vector3d centre, normal, u, v;
    double hu, hv;
  };
  const double hx = b.size_x / 2, hy = b.size_y / 2, hz = b.size_z / 2;
  const Face faces[5] = {{ctr + 2 * hz * az, az, ax, ay, hx, hy},
                         {ctr + hx * ax + hz * az, ax, ay, az, hy, hz},
                         {ctr - hx * ax + hz * az, -ax, ay, az, hy, hz},
                         {ctr + hy * ay + hz * az, ay, ax, az, hx, hz},
                         {ctr - hy * ay + hz * az, -ay, ax, az, hx, hz}};
  std::vector<Eigen::Vector3d> out;
  for (const Face& f : faces) {
    if ((eye - f.centre).dot(f.normal) <= 0) continue;
    const int nu = static_cast<int>(std::round(2 * f.hu / step)), nv = static_cast<int>(std::round(2 * f.hv / step));
    for (int i = 0; i <= nu; ++i)
      for (int j = 0; j <= nv; ++j)
        out.push_back(f.centre + (-f.hu + 2 * f.hu * i / nu) * f.u + (-f.hv + 2 * f.hv * j / nv) * f.v +
                      (noise > 0 ? n(rng) : 0.0) * f.normal);
  }
  return out;
}

double YawError(double a, double b) { return std::abs(std::remainder(a - b, 180.0)); }

TEST(FitBox, ExactPointsGiveTheBox) {
  const BoxFitContext ctx = Cameras();
  const std::vector<Eigen::Vector3d> pts = VisibleFaces(kTruth, ctx.left_center, 0.003, 0.0, 1);
  const BoxFitResult r = FitBox(pts, {}, ctx, BoxFitOptions{});
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_EQ(r.points, static_cast<int>(pts.size()));
  EXPECT_EQ(r.visible_faces, 3);  // top and the two sides towards the cameras
  EXPECT_NEAR(r.box.length(), kTruth.length(), 2e-4);
  EXPECT_NEAR(r.box.width(), kTruth.width(), 2e-4);
  EXPECT_NEAR(r.box.height(), kTruth.height(), 2e-4);
  EXPECT_NEAR(r.box.cx, kTruth.cx, 2e-4);
  EXPECT_NEAR(r.box.cy, kTruth.cy, 2e-4);
  EXPECT_LT(YawError(r.box.yaw_deg, kTruth.yaw_deg), 0.2);
  EXPECT_GE(r.box.size_x, r.box.size_y);  // the contract's length >= width
  EXPECT_LT(r.residual_scale, 1e-4);
  // Every solve is on record, the first one first; on exact points it is the box, and the
  // figures carry each one.
  ASSERT_GE(r.solves.size(), 2u);  // first, then the start turned diagonal_start_deg
  EXPECT_EQ(r.solves[0].name, "first");
  EXPECT_EQ(r.solves[1].name, "diagonal");
  EXPECT_TRUE(r.solves[0].finite);
  EXPECT_NEAR(r.solves[0].box.height(), kTruth.height(), 2e-4);
  EXPECT_NEAR(std::max(r.solves[0].box.size_x, r.solves[0].box.size_y), kTruth.length(), 2e-4);
  EXPECT_NEAR(r.solves[0].final_cost, r.final_cost, 1e-12 + 1e-9 * r.final_cost);
  EXPECT_EQ(r.Figures()["solves"].size(), r.solves.size());
}

TEST(FitBox, NoisyPointsWithinTheirSigma) {
  const BoxFitContext ctx = Cameras();
  const std::vector<Eigen::Vector3d> pts = VisibleFaces(kTruth, ctx.left_center, 0.003, 0.001, 7);
  const BoxFitResult r = FitBox(pts, {}, ctx, BoxFitOptions{});
  ASSERT_TRUE(r.ok) << r.reason;
  ASSERT_TRUE(r.covariance_ok);
  // 1 mm noise on ~2000 points: the dimensions to about a millimetre ...
  EXPECT_NEAR(r.box.length(), kTruth.length(), 1.5e-3);
  EXPECT_NEAR(r.box.width(), kTruth.width(), 1.5e-3);
  EXPECT_NEAR(r.box.height(), kTruth.height(), 1.5e-3);
  EXPECT_LT(YawError(r.box.yaw_deg, kTruth.yaw_deg), 1.5);
  // ... and a 1-sigma that is positive, covers that error at 3 sigma and is not vacuous.
  for (const auto& [sigma, err] : {std::pair{r.sigma_length, r.box.length() - kTruth.length()},
                                   std::pair{r.sigma_width, r.box.width() - kTruth.width()},
                                   std::pair{r.sigma_height, r.box.height() - kTruth.height()}}) {
    EXPECT_GT(sigma, 0);
    EXPECT_LT(sigma, 0.005);
    EXPECT_LT(std::abs(err), 3 * sigma);
  }
  EXPECT_NEAR(r.residual_scale, 0.001, 0.0005);  // the MAD scale sees the noise
  EXPECT_GT(r.mean_depth, 0.4);
}

TEST(FitBox, TooFewPoints) {
  const std::vector<Eigen::Vector3d> few(5, Eigen::Vector3d(0.4, 0, 0.1));
  const BoxFitResult r = FitBox(few, {}, Cameras(), BoxFitOptions{});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("too few obstacle points"), std::string::npos) << r.reason;
}

// The seen-floor refit (BoxFitOptions::seen_floor_refit). Stray points at the top's
// height 3 cm beyond the box's +x face (mismatches) make the fit 3 cm too long, over floor
// that both cameras see there. The refit solves again with that seen floor costing its
// depth inside the footprint, and is kept only when the count then says the box no longer
// stands on it: with a count that never clears, the fit is the one without the refit, to
// the bit; with one that clears, the refit is shorter and its sigma holds half of how far
// the box moved.
TEST(FitBox, SeenFloorRefitIsKeptOnlyOffTheFloor) {
  std::vector<Eigen::Vector3d> pts = VisibleFaces(kTruth, Cameras().left_center, 0.003, 0.0005, 3);
  const double c = std::cos(Deg2Rad(kTruth.yaw_deg)), s = std::sin(Deg2Rad(kTruth.yaw_deg));
  auto at = [&](double a, double b, double z) {
    return Eigen::Vector3d(kTruth.cx + c * a - s * b, kTruth.cy + s * a + c * b, z);
  };
  const double hx = kTruth.size_x / 2, hy = kTruth.size_y / 2;
  std::vector<Eigen::Vector3d> floor;
  for (double a = hx + 0.001; a < hx + 0.03; a += 0.003)
    for (double b = -hy; b <= hy; b += 0.003) pts.push_back(at(a, b, kTruth.size_z));
  for (double a = hx + 0.001; a < hx + 0.03; a += 0.001)
    for (double b = -hy; b <= hy; b += 0.001) floor.push_back(at(a, b, 0.0));
  const BoxFitResult plain = FitBox(pts, {}, Cameras(), BoxFitOptions{});
  ASSERT_TRUE(plain.ok) << plain.reason;
  ASSERT_GT(plain.box.length(), kTruth.length() + 0.02);  // the strays' 3 cm, most of it

  BoxFitContext never = Cameras();
  never.seen_floor = floor;
  never.seen_floor_under = [](const Box&) { return 500; };
  const BoxFitResult kept = FitBox(pts, {}, never, BoxFitOptions{});
  ASSERT_TRUE(kept.ok);
  EXPECT_FALSE(kept.floor_refit);
  EXPECT_EQ(kept.floor_refit_under[0], 500);
  EXPECT_EQ(kept.floor_refit_under[1], 500);
  EXPECT_EQ(kept.box.size_x, plain.box.size_x);
  EXPECT_EQ(kept.box.size_y, plain.box.size_y);
  EXPECT_EQ(kept.sigma_length, plain.sigma_length);

  // The count of seen floor points more than the margin inside the footprint.
  BoxFitContext clears = Cameras();
  clears.seen_floor = floor;
  clears.seen_floor_margin = 0.005;
  clears.seen_floor_under = [&floor, m = clears.seen_floor_margin](const Box& b) {
    const double bc = std::cos(Deg2Rad(b.yaw_deg)), bs = std::sin(Deg2Rad(b.yaw_deg));
    int n = 0;
    for (const Eigen::Vector3d& q : floor) {
      const double dx = q.x() - b.cx, dy = q.y() - b.cy;
      n += std::abs(bc * dx + bs * dy) < b.size_x / 2 - m && std::abs(-bs * dx + bc * dy) < b.size_y / 2 - m;
    }
    return n >= 100 ? n : 0;
  };
  const BoxFitResult refit = FitBox(pts, {}, clears, BoxFitOptions{});
  ASSERT_TRUE(refit.ok);
  EXPECT_TRUE(refit.floor_refit);
  EXPECT_GT(refit.floor_refit_under[0], 100);
  EXPECT_EQ(refit.floor_refit_under[1], 0);
  EXPECT_LT(refit.box.length(), plain.box.length() - 0.01);
  EXPECT_NEAR(refit.box.width(), plain.box.width(), 0.003);
  EXPECT_NEAR(refit.floor_refit_shift[0], plain.box.length() - refit.box.length(), 1e-9);
  EXPECT_GE(refit.sigma_length, 0.5 * refit.floor_refit_shift[0]);
}

}  // namespace box_fit_test
}  // namespace
}  // namespace stepover::pipeline
