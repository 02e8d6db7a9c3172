#pragma once
// The input of `measure`/`stereo`: a folder with left.png, right.png, calib.yml,
// rendered or from a real camera. Unrectified pairs (R1/R2 not identity or D non-zero)
// are rectified first (core/rectify.h); every stage works in the rectified frame.
#include <string>

#include <opencv2/core.hpp>

#include "core/calib.h"

namespace stepover::pipeline {

struct StereoInput {
  std::string dir;
  cv::Mat left, right;   // rectified, CV_8UC3 BGR (16-bit inputs scaled to 8-bit)
  StereoCalib calib;     // of the rectified pair (K = P's left 3x3, D = 0, R1 = R2 = I)
  bool rectified_here = false;  // true when the input was rectified by us
};

// Loads DIR/left.png, DIR/right.png, DIR/calib.yml. InputError naming the file and what
// is wrong: missing/unreadable image, size mismatch between images or with calib.yml,
// channel mismatch, calibration missing a key.
StereoInput LoadStereoInput(const std::string& dir);

// An image as the stages take it: CV_8UC3 BGR. 16-bit is scaled by 1/257 (full range to
// full range, the contract's PNG convention), grey is replicated, BGRA drops alpha; an
// 8-bit BGR image is returned as is (shared, not copied). Precondition: 8- or 16-bit
// with 1, 3 or 4 channels (LoadStereoInput checks files; in-memory callers own theirs).
cv::Mat ToBgr8(const cv::Mat& img);

// An in-memory, already rectified pair (a render, say) as the stages' input.
StereoInput MakeStereoInput(const cv::Mat& left, const cv::Mat& right, const StereoCalib& calib,
                            std::string dir);

}  // namespace stepover::pipeline
