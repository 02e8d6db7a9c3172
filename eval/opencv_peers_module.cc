// The stereo half of the module stepover-opencv.so (eval/opencv_peers.h): the OpenCV
// contrib peers of eval/real_stereo.h.
#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/stereo/quasi_dense_stereo.hpp>
#include <opencv2/ximgproc/disparity_filter.hpp>

#include "eval/opencv_peers.h"

namespace stepover::eval {
namespace {
using internal::Gray;
using internal::kInf;
using internal::Ms;
using internal::SixteenMultiple;

// OpenCV's disparity_filtering sample (ximgproc), its SGBM defaults: a left and a right
// SGBM_3WAY matcher (window 3, P1 = 24 w^2, P2 = 96 w^2, preFilterCap 63), the WLS filter
// (lambda 8000, sigma_color 1.5) guided by the left image, with the left-right confidence.
StereoMatcherResult RunOpenCvSgbmWls(const cv::Mat& left, const cv::Mat& right, const StereoMatcherOptions& o) {
  StereoMatcherResult r;
  const auto t0 = std::chrono::steady_clock::now();
  const int w = 3;
  const int nd = SixteenMultiple(o.ndisp);
  cv::Ptr<cv::StereoSGBM> left_matcher = cv::StereoSGBM::create(0, nd, w);
  left_matcher->setP1(24 * w * w);
  left_matcher->setP2(96 * w * w);
  left_matcher->setPreFilterCap(63);
  left_matcher->setMode(cv::StereoSGBM::MODE_SGBM_3WAY);
  cv::Ptr<cv::ximgproc::DisparityWLSFilter> wls = cv::ximgproc::createDisparityWLSFilter(left_matcher);
  cv::Ptr<cv::StereoMatcher> right_matcher = cv::ximgproc::createRightMatcher(left_matcher);
  cv::Mat left_disp, right_disp, filtered;
  left_matcher->compute(left, right, left_disp);
  right_matcher->compute(right, left, right_disp);
  wls->setLambda(8000.0);
  wls->setSigmaColor(1.5);
  wls->filter(left_disp, left, filtered, right_disp);  // CV_16S, 4 fractional bits
  filtered.convertTo(r.disparity, CV_32F, 1.0 / 16.0);
  r.disparity.setTo(kInf, filtered < 0);
  r.ms = Ms(t0);
  r.figures = {{"num_disparities", nd}, {"window", w}, {"lambda", 8000.0}, {"sigma_color", 1.5},
               {"valid", cv::countNonZero(filtered >= 0)}};
  return r;
}

// OpenCV contrib's cv::stereo::QuasiDenseStereo with its default parameters (LK-tracked
// GFTT seeds, best-first ZNCC propagation): the library's own seed-and-grow peer of the
// paper's matcher. Its disparity map holds |p_left - p_right| (NaN = no match): the
// signed horizontal disparity is taken from the dense matches instead, with no
// constraint added (a match off the row keeps its x difference).
StereoMatcherResult RunQuasiDense(const cv::Mat& left, const cv::Mat& right, const StereoMatcherOptions& o) {
  StereoMatcherResult r;
  const auto t0 = std::chrono::steady_clock::now();
  const cv::Mat gl = Gray(left), gr = Gray(right);
  cv::Ptr<cv::stereo::QuasiDenseStereo> qds = cv::stereo::QuasiDenseStereo::create(gl.size());
  qds->process(gl, gr);
  std::vector<cv::stereo::MatchQuasiDense> dense, sparse;
  qds->getDenseMatches(dense);
  qds->getSparseMatches(sparse);
  r.disparity = cv::Mat(gl.size(), CV_32F, cv::Scalar(kInf));
  int valid = 0, off_range = 0;
  for (const auto& m : dense) {
    if (m.p0.x < 0 || m.p0.y < 0 || m.p0.x >= gl.cols || m.p0.y >= gl.rows) continue;
    const float d = static_cast<float>(m.p0.x - m.p1.x);
    if (d < 0 || d >= o.ndisp) {  // outside the searched range: the other matchers cannot answer it
      ++off_range;
      continue;
    }
    float& out = r.disparity.at<float>(m.p0.y, m.p0.x);
    if (!std::isfinite(out)) ++valid;
    out = d;
  }
  r.ms = Ms(t0);
  r.figures = {{"seeds", sparse.size()}, {"dense_matches", dense.size()}, {"valid", valid}, {"off_range", off_range}};
  return r;
}

const OpencvPeersApi kApi{RunOpenCvSgbmWls, RunQuasiDense};

}  // namespace
}  // namespace stepover::eval

extern "C" __attribute__((visibility("default"))) const void* stepover_opencv_peers_api() {
  return &stepover::eval::kApi;
}
