#pragma once
// The input of `measure`/`stereo`: a folder with left.png, right.png, calib.yml,
// rendered or from a real camera. Unrectified pairs (R1/R2 not identity or D non-zero)
// are rectified first (pipeline/rectify.h); every stage works in the rectified frame.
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

}  // namespace stepover::pipeline
