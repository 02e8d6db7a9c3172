#pragma once
// Full-frame dense matching for `stepover stereo` and the real-data report: the
// project's matchers (the paper's SIFT-seeded region growing, the robust method's
// SGBM wrapper) and plain OpenCV SGBM_3WAY as the reference, over a rectified pair.
// Also reads Middlebury calib.txt (2014 / ETH3D form) into a StereoCalib.
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/calib.h"

namespace stepover::eval {

struct MiddleburyCalib {
  StereoCalib calib;   // rectified rig: P1 = [cam0 | 0], P2 = [cam1 | -f B], R = I
  int ndisp = 0;       // disparity range [0, ndisp) (Middlebury's bound; ETH3D writes the width)
  double vmin = 0, vmax = 0;  // tight GT bounds where given (0 if absent)
};

// Middlebury calib.txt: cam0, cam1 ("[f 0 cx; 0 f cy; 0 0 1]"), doffs, baseline (mm),
// width, height, ndisp; other keys ignored. InputError naming the missing/bad key.
MiddleburyCalib ReadMiddleburyCalibTxt(const std::string& path);

// A `--calib FILE`: calib.yml (contract) or calib.txt (Middlebury), by extension.
// `ndisp` is set from calib.txt, 0 for calib.yml.
MiddleburyCalib ReadAnyCalib(const std::string& path);

struct StereoMatcherOptions {
  // "grow": the paper's matcher over the full frame: SIFT matches (sparse_matching.h)
  //   seed best-first ZNCC region growing (region_growing.h), sub-pixel.
  // "sgbm": the robust method's wrapper (sgbm_disparity.h), mode 3way, block
  //   `block_size`, left-right check and edge cleaning, sub-pixel.
  // "opencv-sgbm": plain cv::StereoSGBM MODE_SGBM_3WAY, block `block_size`, the OpenCV
  //   stereo_match sample's penalties (P1 = 8 cn b^2, P2 = 32 cn b^2), disp12MaxDiff 1,
  //   uniqueness 10, speckle 100/32; the reference of issue 6.
  std::string method = "grow";
  // Disparities searched: [0, ndisp) (rounded up to a multiple of 16 for SGBM).
  int ndisp = 128;
  int block_size = 5;
  void Check() const;  // InputError on an unknown method / bad range
};

struct StereoMatcherResult {
  cv::Mat disparity;      // CV_32F, left view, d = x_left - x_right, inf = no match
  double ms = 0;          // matching time (excludes image loading)
  nlohmann::json figures; // the matcher's own counts (seeds, matched pixels, ...)
};

// `left`, `right`: rectified, same size, CV_8UC1 or CV_8UC3 (BGR).
StereoMatcherResult RunStereoMatcher(const cv::Mat& left, const cv::Mat& right, const StereoMatcherOptions& options);

}  // namespace stepover::eval
