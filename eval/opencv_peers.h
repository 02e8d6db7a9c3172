#pragma once
// The OpenCV contrib peers of eval/real_stereo.h ("opencv-sgbm-wls": ximgproc's WLS
// filter; "opencv-qds": the stereo module's QuasiDenseStereo), in the lazily loaded
// module stepover-opencv.so (core/module.h): ximgproc and stereo pull in imgcodecs and
// its hundred libraries, which the program loads only when such a peer runs.
#include <chrono>
#include <limits>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "eval/real_stereo.h"

namespace stepover::eval {

// The module's table (eval/opencv_peers_module.cc); the images are checked by
// RunStereoMatcher.
struct OpencvPeersApi {
  StereoMatcherResult (*sgbm_wls)(const cv::Mat& left, const cv::Mat& right, const StereoMatcherOptions& options);
  StereoMatcherResult (*quasi_dense)(const cv::Mat& left, const cv::Mat& right, const StereoMatcherOptions& options);
};

// The table, the module loaded on first use; std::runtime_error if it cannot be found.
const OpencvPeersApi& OpencvPeers();

// What the matchers of real_stereo.cc and the module's share.
namespace internal {
constexpr float kInf = std::numeric_limits<float>::infinity();

inline double Ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

inline int SixteenMultiple(int n) { return std::max(16, (n + 15) / 16 * 16); }

inline cv::Mat Gray(const cv::Mat& img) {
  if (img.channels() == 1) return img;
  cv::Mat g;
  cv::cvtColor(img, g, cv::COLOR_BGR2GRAY);
  return g;
}
}  // namespace internal

}  // namespace stepover::eval
