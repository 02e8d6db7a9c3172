#pragma once
// Full-frame dense matching for `stepover stereo` and the real-data report: the
// project's matchers (the paper's SIFT-seeded region growing, the robust method's
// SGBM wrapper) and OpenCV's as peers (plain SGBM_3WAY, SGBM + ximgproc's WLS filter,
// contrib's QuasiDenseStereo), over a rectified pair.
// Also reads Middlebury calib.txt (2014 / ETH3D form) into a StereoCalib.
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/calib.h"
#include "pipeline/stereo/region_growing.h"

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
  //   and ZNCC grid seeds seed best-first ZNCC region growing (region_growing.h,
  //   FullFrameGrowing), sub-pixel.
  // "sgbm": the robust method's wrapper (sgbm_disparity.h), mode 3way, block
  //   `block_size`, left-right check and edge cleaning, sub-pixel.
  // "opencv-sgbm": plain cv::StereoSGBM MODE_SGBM_3WAY, block `block_size`, the OpenCV
  //   stereo_match sample's penalties (P1 = 8 cn b^2, P2 = 32 cn b^2), disp12MaxDiff 1,
  //   uniqueness 10, speckle 100/32; the reference of issue 6.
  // "opencv-sgbm-wls": SGBM_3WAY left and right, then ximgproc's WLS filter, with OpenCV's
  //   disparity_filtering sample's settings (window 3, lambda 8000, sigma_color 1.5).
  // "opencv-qds": OpenCV contrib's cv::stereo::QuasiDenseStereo, default parameters
  //   (seed-and-grow like the paper's matcher); horizontal disparity of its dense matches.
  std::string method = "grow";
  // Disparities searched: [0, ndisp) (rounded up to a multiple of 16 for SGBM).
  int ndisp = 128;
  int block_size = 5;
  void Check() const;  // InputError on an unknown method / bad range
};

// The region growing of "grow" over a full frame (pipeline/stereo/region_growing.h with
// a 7x7 window, ZNCC >= 0.6, texture >= 0.5; the rest as the paper's method has it). The
// paper's method keeps its own settings inside the obstacle's mask. Measured on
// MiddEval3 trainingQ (docs/real_data.md): 72 % coverage, bad-2 8.8 % of covered pixels,
// where the obstacle settings (5x5, 0.8, 1.5) cover 50 %.
pipeline::RegionGrowingOptions FullFrameGrowing();

struct StereoMatcherResult {
  cv::Mat disparity;      // CV_32F, left view, d = x_left - x_right, inf = no match
  double ms = 0;          // matching time (excludes image loading)
  nlohmann::json figures; // the matcher's own counts (seeds, matched pixels, ...)
};

// `left`, `right`: rectified, same size, CV_8UC1 or CV_8UC3 (BGR).
StereoMatcherResult RunStereoMatcher(const cv::Mat& left, const cv::Mat& right, const StereoMatcherOptions& options);

}  // namespace stepover::eval
