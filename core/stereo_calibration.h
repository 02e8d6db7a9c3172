#pragma once
// Stereo calibration of a real rig from chessboard pairs (OpenCV's stereo_calib
// recipe): sub-pixel chessboard corners, per-camera cv::calibrateCamera as the
// initial guess, joint cv::stereoCalibrate, one round of rejecting badly reprojected
// pairs, then cv::stereoRectify for the contract's R1, R2, P1, P2, Q.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/calib.h"

namespace stepover {

struct StereoCalibrationOptions {
  // Inner corners per row x per column of the chessboard (OpenCV's 9x6 sample board).
  cv::Size board{9, 6};
  // Side of one square in metres (the OpenCV/Bouguet set: 30 mm); sets T's unit.
  double square = 0.03;
  // cornerSubPix half window (px): OpenCV's sample uses 11x11 on 640x480.
  int subpix_half_window = 11;
  // Radial k1, k2 and tangential p1, p2 only (k3 fixed at 0), as Bouguet's reference.
  bool fix_k3 = true;
  // A pair whose stereo reprojection RMS exceeds this (px) after the first joint fit
  // is rejected and the fit redone without it.
  double max_pair_rms = 1.0;
  // cv::stereoRectify free scaling: -1 OpenCV's default, 0 only valid pixels, 1 all pixels.
  double alpha = 0;
  void Check() const;
};

struct CalibrationPair {
  std::string left, right;  // the image files (or "pair k" for in-memory images)
  bool used = false;
  std::string reason;       // why it was rejected ("" when used)
  double rms = 0;           // per-pair stereo reprojection RMS (px), when fitted
};

struct StereoCalibrationResult {
  StereoCalib calib;          // everything in the contract's calib.yml, T in metres
  double rms = 0;             // cv::stereoCalibrate's RMS reprojection error (px)
  double rms_left = 0, rms_right = 0;  // per-camera cv::calibrateCamera RMS (px)
  int pairs_used = 0;
  std::vector<CalibrationPair> pairs;  // every input pair, in order
  double ms = 0;
  nlohmann::json ToJson() const;
};

// Calibrates from matching lists of left/right image files (pair i = left[i], right[i]).
// Unreadable images, size mismatches and boards not found are per-pair rejections
// (with the reason); InputError when the lists differ in length or fewer than 3 pairs
// remain.
StereoCalibrationResult CalibrateStereo(const std::vector<std::string>& left_paths,
                                        const std::vector<std::string>& right_paths,
                                        const StereoCalibrationOptions& options = {});

// The same from images in memory (8-bit gray or BGR); `names` label the pairs.
StereoCalibrationResult CalibrateStereo(const std::vector<cv::Mat>& left, const std::vector<cv::Mat>& right,
                                        const std::vector<std::string>& names,
                                        const StereoCalibrationOptions& options = {});

}  // namespace stepover
