// The scene key `prior`: what the robot believes about its rig, with error. It changes
// calib.yml (the believed floor, and the believed rig where focal or baseline sigmas are
// set), never the images or the ground truth; truth.json carries the true values.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>

#include "core/atomic_file.h"
#include "core/calib.h"
#include "core/geometry.h"
#include "render/ground_truth.h"
#include "render/stereo_pair.h"
#include "tests/render/test_scenes.h"

namespace stepover::render {
namespace {
namespace prior_test {

bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  const cv::Mat ac = a.isContinuous() ? a : a.clone(), bc = b.isContinuous() ? b : b.clone();
  return std::memcmp(ac.data, bc.data, ac.total() * ac.elemSize()) == 0;
}

TEST(Prior, ChangesCalibYmlNotTheImagesOrTheTruth) {
  Scene exact = testing::SmallScene("paper_box", 0.25);
  Scene believed = exact;
  believed.has_prior = true;
  believed.prior.camera_height_sigma = 0.003;
  believed.prior.pitch_sigma = 0.3;
  believed.prior.roll_sigma = 0.3;
  believed.prior.focal_sigma_rel = 0.01;
  believed.prior.baseline_sigma_rel = 0.01;
  RenderOptions ro;
  ro.progress = false;
  const StereoPair a = RenderStereoPair(exact, ro), b = RenderStereoPair(believed, ro);
  // Images and ground truth: the same bytes.
  EXPECT_TRUE(SameBytes(a.left, b.left));
  EXPECT_TRUE(SameBytes(a.right, b.right));
  EXPECT_TRUE(SameBytes(a.disp0, b.disp0));
  EXPECT_TRUE(SameBytes(a.depth_left, b.depth_left));
  EXPECT_TRUE(SameBytes(a.mask_left, b.mask_left));
  EXPECT_EQ(a.truth["boxes"], b.truth["boxes"]);
  EXPECT_EQ(a.truth["decision"], b.truth["decision"]);
  EXPECT_EQ(a.truth["camera_height"], b.truth["camera_height"]);
  EXPECT_EQ(a.truth["floor_plane_left"], b.truth["floor_plane_left"]);
  // calib.yml: the belief, off by the recorded draw; truth.json: the true rig.
  ASSERT_TRUE(b.truth.contains("calib_truth"));
  ASSERT_TRUE(b.truth.contains("prior_error"));
  EXPECT_FALSE(a.truth.contains("calib_truth"));
  const auto& ct = b.truth["calib_truth"];
  EXPECT_DOUBLE_EQ(ct["camera_height"].get<double>(), *a.calib.camera_height);
  EXPECT_DOUBLE_EQ(ct["fx"].get<double>(), a.calib.f());
  EXPECT_DOUBLE_EQ(ct["baseline"].get<double>(), a.calib.baseline());
  const auto& e = b.truth["prior_error"];
  EXPECT_NEAR(*b.calib.camera_height - *a.calib.camera_height, e["camera_height"].get<double>(), 1e-12);
  EXPECT_NE(e["camera_height"].get<double>(), 0.0);
  EXPECT_NEAR(b.calib.f() / a.calib.f() - 1, e["focal_rel"].get<double>(), 1e-12);
  EXPECT_NEAR(b.calib.baseline() / a.calib.baseline() - 1, e["baseline_rel"].get<double>(), 1e-12);
  EXPECT_DOUBLE_EQ(b.calib.cx(), a.calib.cx());
  // The believed floor is the true one turned by the drawn pitch and roll (a roll about
  // the optical axis, pitched down, turns the floor's normal by roll * cos(pitch)).
  const cv::Vec4d fa = *a.calib.floor_plane, fb = *b.calib.floor_plane;
  const double angle = Rad2Deg(std::acos(std::min(1.0, fa[0] * fb[0] + fa[1] * fb[1] + fa[2] * fb[2])));
  const double expected =
      std::hypot(e["pitch"].get<double>(), e["roll"].get<double>() * std::cos(Deg2Rad(exact.camera.pitch)));
  EXPECT_NEAR(angle, expected, 0.02 * expected + 1e-6);
  EXPECT_NEAR(fb[3], *b.calib.camera_height, 1e-12);  // d is the camera's height above the floor
  // The StereoPair keeps both; written, calib.yml holds the belief and reads back as such.
  EXPECT_EQ(b.calib_true.f(), a.calib.f());
  const std::string dir = testing::TestDir("prior");
  std::filesystem::remove_all(dir);
  WriteStereoPair(dir, b);
  const StereoCalib back = ReadCalibYml(dir + "/calib.yml");
  EXPECT_NEAR(*back.camera_height, *b.calib.camera_height, 1e-9);
  EXPECT_NEAR(back.f(), b.calib.f(), 1e-9);
}

TEST(Prior, DrawsHaveTheSigmasAndDependOnTheSeedOnly) {
  Scene s = testing::SmallScene("paper_box", 0.25);
  s.has_prior = true;
  s.prior.camera_height_sigma = 0.003;
  s.prior.pitch_sigma = 0.3;
  const StereoCalib truth = SceneCalib(s);
  double sh = 0, sp = 0, sr = 0;
  const int n = 4000;
  for (int k = 0; k < n; ++k) {
    s.seed = 1000 + k;
    PriorDraw d;
    BelievedCalib(s, truth, &d);
    sh += d.camera_height * d.camera_height;
    sp += d.pitch * d.pitch;
    sr += d.roll * d.roll;
    EXPECT_EQ(d.focal_rel, 0.0);
    PriorDraw again;
    BelievedCalib(s, truth, &again);
    EXPECT_EQ(d.camera_height, again.camera_height);
  }
  EXPECT_NEAR(std::sqrt(sh / n), 0.003, 0.003 * 0.05);
  EXPECT_NEAR(std::sqrt(sp / n), 0.3, 0.3 * 0.05);
  EXPECT_EQ(sr, 0.0);
  // No focal/baseline sigma: the rig's matrices are the truth's, byte for byte.
  const StereoCalib b = BelievedCalib(s, truth);
  EXPECT_EQ(b.P1, truth.P1);
  EXPECT_EQ(b.P2, truth.P2);
  EXPECT_EQ(b.Q, truth.Q);
  // All sigmas 0 reproduces the exact calibration.
  s.prior = PriorSpec{};
  const StereoCalib z = BelievedCalib(s, truth);
  EXPECT_EQ(*z.camera_height, *truth.camera_height);
  EXPECT_EQ(*z.floor_plane, *truth.floor_plane);
}

}  // namespace prior_test
}  // namespace
}  // namespace stepover::render
