#pragma once
// Rectification of a calibrated, unrectified (or distorted) stereo pair with OpenCV.
#include <opencv2/core.hpp>

#include "core/calib.h"

namespace stepover {

struct RectifiedPair {
  cv::Mat left, right;
  StereoCalib calib;  // the rectified rig: K1 = K2 = P1(:, 0:3), D = 0, R = I, R1 = R2 = I, same P1, P2, Q;
                      // floor_plane rotated into the rectified left frame (X_rect = R1 X_orig)
};

// cv::initUndistortRectifyMap(K, D, R_i, P_i) + cv::remap (bicubic: bilinear blurs enough
// to move the paper method's length by 1.6 mm) for each eye.
// Needs calib.R1/R2/P1/P2 (as cv::stereoRectify writes them).
RectifiedPair Rectify(const cv::Mat& left, const cv::Mat& right, const StereoCalib& calib);

}  // namespace stepover
