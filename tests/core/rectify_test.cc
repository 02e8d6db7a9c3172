// Rectification (core/rectify.h): a rendered rectified pair is warped into an
// unrectified, distorted one by a known camera (other K, radial + tangential distortion,
// each eye rotated), with the calib.yml such a rig would have; Rectify must give the
// rendered images back within 0.5 px, and `measure` (the paper's method) the same box.
#include "core/rectify.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "core/calib.h"
#include "core/image_io.h"
#include "pipeline/paper/paper_method.h"
#include "pipeline/robust/robust_method.h"
#include "pipeline/stereo_input.h"
#include "render/scene.h"
#include "render/stereo_pair.h"
#include "tests/render_cache.h"

namespace stepover::pipeline {
namespace {
namespace rectify_test {

// The unrectified rig: camera i's own frame is X_orig = Rot_i X_rect (X_rect the
// rendered rectified frame), with intrinsics Ku and distortion D.
struct RealRig {
  cv::Matx33d Ku, Rl, Rr;
  cv::Mat D;
};

RealRig MakeRig(const StereoCalib& rect) {
  RealRig r;
  r.Ku = cv::Matx33d(rect.f() * 0.96, 0, rect.cx() + 5.0, 0, rect.f() * 0.965, rect.cy() - 4.0, 0, 0, 1);
  r.D = (cv::Mat_<double>(1, 5) << -0.22, 0.06, 0.0012, -0.0008, 0.0);
  cv::Rodrigues(cv::Vec3d(0.012, -0.021, 0.015), r.Rl);
  cv::Rodrigues(cv::Vec3d(-0.016, 0.009, -0.011), r.Rr);
  return r;
}

// What the distorted camera sees: for each of its pixels, undistort, rotate into the
// rectified frame, project with the rectified K and sample the rendered image there.
cv::Mat Distort(const cv::Mat& rect_img, const cv::Matx33d& K_rect, const RealRig& rig, const cv::Matx33d& Rot) {
  std::vector<cv::Point2f> px;
  px.reserve(rect_img.total());
  for (int y = 0; y < rect_img.rows; ++y)
    for (int x = 0; x < rect_img.cols; ++x) px.emplace_back(static_cast<float>(x), static_cast<float>(y));
  std::vector<cv::Point2f> src;
  cv::undistortPoints(px, src, cv::Mat(rig.Ku), rig.D, cv::Mat(Rot.t()), cv::Mat(K_rect),
                          cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-10));
  cv::Mat map(rect_img.size(), CV_32FC2, src.data());
  cv::Mat out;
  cv::remap(rect_img, out, map.clone(), cv::noArray(), cv::INTER_LANCZOS4, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  return out;
}

StereoCalib UnrectifiedCalib(const StereoCalib& rect, const RealRig& rig) {
  StereoCalib c = rect;
  c.K1 = c.K2 = rig.Ku;
  c.D1 = rig.D.clone();
  c.D2 = rig.D.clone();
  // X_orig_r = Rr (X_rect_l - (B, 0, 0)) = Rr Rl^T X_orig_l - Rr (B, 0, 0).
  c.R = rig.Rr * rig.Rl.t();
  c.T = -(rig.Rr * cv::Vec3d(rect.baseline(), 0, 0));
  c.R1 = rig.Rl.t();  // X_rect = R1 X_orig (cv::stereoRectify's convention)
  c.R2 = rig.Rr.t();
  if (rect.floor_plane) {
    const cv::Vec4d p = *rect.floor_plane;
    const cv::Vec3d n = rig.Rl * cv::Vec3d(p[0], p[1], p[2]);
    c.floor_plane = cv::Vec4d(n[0], n[1], n[2], p[3]);
  }
  return c;
}

// LK displacement of corners of `a` found in `b` (central region), sorted.
std::vector<double> Displacements(const cv::Mat& a, const cv::Mat& b, int margin) {
  cv::Mat ga, gb;
  cv::cvtColor(a, ga, cv::COLOR_BGR2GRAY);
  cv::cvtColor(b, gb, cv::COLOR_BGR2GRAY);
  cv::Mat roi(ga.size(), CV_8U, cv::Scalar(0));
  roi(cv::Rect(margin, margin, ga.cols - 2 * margin, ga.rows - 2 * margin)).setTo(255);
  std::vector<cv::Point2f> p0, p1;
  cv::goodFeaturesToTrack(ga, p0, 500, 0.002, 8, roi);
  std::vector<uchar> ok;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(ga, gb, p0, p1, ok, err, cv::Size(21, 21), 3,
                           cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 50, 1e-4));
  std::vector<double> d;
  for (size_t i = 0; i < p0.size(); ++i)
    if (ok[i]) d.push_back(cv::norm(p1[i] - p0[i]));
  std::sort(d.begin(), d.end());
  return d;
}

double Pct(const std::vector<double>& v, double q) { return v.empty() ? 1e9 : v[static_cast<size_t>(q * (v.size() - 1))]; }

// The paper's 640x480 box scene, rendered once, and its distorted twin.
struct Fixture {
  render::StereoPair pair;
  RealRig rig;
  cv::Mat dl, dr;
  StereoCalib calib;
};

const Fixture& Get() {
  static const Fixture f = [] {
    Fixture f;
    render::Scene scene = render::LoadScene(std::string(STEPOVER_SOURCE_DIR) + "/scenes/paper_box.json");
    scene.render.spp = 9;
    // Noise-free, so that the comparison sees the resampling and not the sensor noise.
    scene.sensor.read_sigma = 0;
    scene.sensor.full_well = 0;
    f.pair = stepover::testing::RenderForTest(scene);
    f.rig = MakeRig(f.pair.calib);
    const cv::Matx33d K_rect = f.pair.calib.P1.get_minor<3, 3>(0, 0);
    f.dl = Distort(f.pair.left, K_rect, f.rig, f.rig.Rl);
    f.dr = Distort(f.pair.right, K_rect, f.rig, f.rig.Rr);
    f.calib = UnrectifiedCalib(f.pair.calib, f.rig);
    return f;
  }();
  return f;
}

TEST(Rectify, DistortedRotatedPairIsRectifiedBack) {
  const Fixture& f = Get();
  const render::StereoPair& pair = f.pair;
  const StereoCalib& rect = pair.calib;
  const cv::Mat &dl = f.dl, &dr = f.dr;
  const StereoCalib& calib = f.calib;
  ASSERT_FALSE(calib.IsRectified());

  const RectifiedPair r = Rectify(dl, dr, calib);
  // The rectified rig is the rendered one.
  EXPECT_TRUE(r.calib.IsRectified());
  EXPECT_NEAR(r.calib.f(), rect.f(), 1e-9);
  EXPECT_NEAR(r.calib.baseline(), rect.baseline(), 1e-12);
  EXPECT_LT(cv::norm(r.calib.T - cv::Vec3d(-rect.baseline(), 0, 0)), 1e-12);
  ASSERT_TRUE(r.calib.floor_plane.has_value());
  EXPECT_LT(cv::norm(*r.calib.floor_plane - *rect.floor_plane), 1e-9);

  const int margin = 40;
  for (int eye = 0; eye < 2; ++eye) {
    const cv::Mat& truth = eye == 0 ? pair.left : pair.right;
    const auto before = Displacements(truth, eye == 0 ? dl : dr, margin);
    const auto after = Displacements(truth, eye == 0 ? r.left : r.right, margin);
    ASSERT_GT(after.size(), 80u);
    std::printf("eye %d: %zu corners; distorted median %.2f px p95 %.2f; rectified median %.3f px p95 %.3f max %.3f\n",
                eye, after.size(), Pct(before, 0.5), Pct(before, 0.95), Pct(after, 0.5), Pct(after, 0.95),
                after.back());
    EXPECT_GT(Pct(before, 0.5), 3.0);   // the warp is real
    EXPECT_LT(Pct(after, 0.5), 0.15);   // and undone
    EXPECT_LT(Pct(after, 0.95), 0.5);
  }
}

// The calibrate path: R1/R2/P1/P2 from cv::stereoRectify on the distorted rig's K, D,
// R, T (as `stepover calibrate` writes them) put matching points on the same rows.
TEST(Rectify, StereoRectifyOfTheDistortedRigAlignsRows) {
  const Fixture& f = Get();
  StereoCalib c = f.calib;
  const cv::Size size(c.image_width, c.image_height);
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(cv::Mat(c.K1), c.D1, cv::Mat(c.K2), c.D2, size, cv::Mat(c.R), cv::Mat(c.T), R1, R2, P1, P2, Q,
                    cv::CALIB_ZERO_DISPARITY, 0, size);
  c.R1 = cv::Matx33d(R1);
  c.R2 = cv::Matx33d(R2);
  c.P1 = cv::Matx34d(P1);
  c.P2 = cv::Matx34d(P2);
  c.Q = cv::Matx44d(Q);
  const RectifiedPair r = Rectify(f.dl, f.dr, c);
  EXPECT_NEAR(r.calib.baseline(), f.pair.calib.baseline(), 1e-9);
  EXPECT_TRUE(r.calib.IsRectified());
  // Ground-truth correspondences: rendered left pixel p with GT disparity d sees the
  // same point as right pixel p - (d, 0). Through the real (distorted, rotated) cameras
  // and the new rectification both must land on one row.
  const StereoCalib& rect = f.pair.calib;
  const cv::Matx33d Kinv = rect.P1.get_minor<3, 3>(0, 0).inv();
  auto to_new = [&](const std::vector<cv::Point2f>& px, const cv::Matx33d& Rot, const cv::Mat& Rn, const cv::Mat& Pn) {
    std::vector<cv::Point3f> rays;
    for (const auto& p : px) {
      const cv::Vec3d x = Rot * (Kinv * cv::Vec3d(p.x, p.y, 1.0));
      rays.emplace_back(static_cast<float>(x[0]), static_cast<float>(x[1]), static_cast<float>(x[2]));
    }
    std::vector<cv::Point2f> distorted, out;
    cv::projectPoints(rays, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv::Mat(f.rig.Ku), f.rig.D, distorted);
    cv::undistortPoints(distorted, out, cv::Mat(f.rig.Ku), f.rig.D, Rn, Pn,
                        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-10));
    return out;
  };
  std::vector<cv::Point2f> pl, pr;
  for (int y = 40; y < f.pair.disp0.rows - 40; y += 10)
    for (int x = 40; x < f.pair.disp0.cols - 40; x += 10) {
      const float d = f.pair.disp0.at<float>(y, x);
      if (!std::isfinite(d) || x - d < 40) continue;
      pl.emplace_back(static_cast<float>(x), static_cast<float>(y));
      pr.emplace_back(static_cast<float>(x - d), static_cast<float>(y));
    }
  ASSERT_GT(pl.size(), 500u);
  const auto nl = to_new(pl, f.rig.Rl, R1, P1), nr = to_new(pr, f.rig.Rr, R2, P2);
  double worst = 0;
  int positive = 0;
  for (size_t i = 0; i < nl.size(); ++i) {
    worst = std::max(worst, static_cast<double>(std::abs(nl[i].y - nr[i].y)));
    positive += nl[i].x - nr[i].x > 0;
  }
  std::printf("stereoRectify of the distorted rig: %zu GT correspondences, worst row error %.4f px\n", pl.size(), worst);
  EXPECT_LT(worst, 0.05);
  EXPECT_EQ(positive, static_cast<int>(nl.size()));  // right camera on +x: d > 0
}

// `measure` on the distorted pair (rectified inside LoadStereoInput) must give the
// same box as on the rendered pair, within 1 mm (robust) or 1.5 mm (paper).
void ExpectSameMeasurement(const std::string& method) {
  const Fixture& f = Get();
  const char* tmp = std::getenv("STEPOVER_TEST_TMP");
  const std::string base = std::string(tmp ? tmp : "/tmp") + "/pipeline_rectify_" + method;
  const std::string orig_dir = base + "/rendered", dist_dir = base + "/distorted";
  render::WriteStereoPair(orig_dir, f.pair);
  render::WriteStereoPair(dist_dir, f.pair);
  WriteImageAtomic(dist_dir + "/left.png", f.dl);
  WriteImageAtomic(dist_dir + "/right.png", f.dr);
  WriteCalibYml(dist_dir + "/calib.yml", f.calib);
  const StereoInput in_orig = LoadStereoInput(orig_dir), in_dist = LoadStereoInput(dist_dir);
  EXPECT_FALSE(in_orig.rectified_here);
  ASSERT_TRUE(in_dist.rectified_here);
  ASSERT_TRUE(in_dist.calib.floor_plane.has_value());
  EXPECT_LT(cv::norm(*in_dist.calib.floor_plane - *in_orig.calib.floor_plane), 1e-9);
  auto measure = [&](const StereoInput& in) {
    return method == "paper" ? MeasurePaper(in, PaperOptions{}) : MeasureRobust(in, RobustOptions{});
  };
  const Measurement a = measure(in_orig), b = measure(in_dist);
  ASSERT_FALSE(a.obstacles.empty()) << method << " on the rendered pair: " << a.reason;
  ASSERT_FALSE(b.obstacles.empty()) << method << " on the distorted pair: " << b.reason;
  const Obstacle &oa = a.obstacles[0], &ob = b.obstacles[0];
  std::printf("%s: rendered L %.4f W %.4f H %.4f m; distorted+rectified L %.4f W %.4f H %.4f m\n", method.c_str(),
              oa.length, oa.width, oa.height, ob.length, ob.width, ob.height);
  // The paper method's sparse features move with the resampling of the rectification: its
  // height differed by 1.0 mm on the renderer before issue 10 and by 1.2 mm after (a new
  // noise realisation), so it gets 1.5 mm; the dense robust method stays within 0.1 mm.
  const double tol = method == "paper" ? 1.5e-3 : 1e-3;
  EXPECT_NEAR(ob.length, oa.length, tol);
  EXPECT_NEAR(ob.width, oa.width, tol);
  EXPECT_NEAR(ob.height, oa.height, tol);
}

TEST(Rectify, RobustMeasureIsTheSameOnTheDistortedPair) { ExpectSameMeasurement("robust"); }
TEST(Rectify, PaperMeasureIsTheSameOnTheDistortedPair) { ExpectSameMeasurement("paper"); }

}  // namespace rectify_test
}  // namespace
}  // namespace stepover::pipeline
