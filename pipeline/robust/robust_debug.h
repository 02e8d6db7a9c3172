#pragma once
// `measure --debug DIR` for the robust method (the files both methods write:
// pipeline/debug_output.h): the fitted box (and the initial one) drawn into the left
// image, the disparity, the cloud with the box.
#include <array>
#include <string>

#include <opencv2/core.hpp>

#include "pipeline/robust/robust_method.h"

namespace stepover::pipeline {

// The 8 corners of a floor-frame box, in the left camera frame.
std::array<Eigen::Vector3d, 8> BoxCornersInCamera(const Box& box, const FloorFrame& frame);

// The left image with `box` drawn (12 edges), projected through calib's P1.
void DrawBox(cv::Mat* image, const Box& box, const FloorFrame& frame, const StereoCalib& calib,
             const cv::Scalar& bgr, int thickness = 1);

// Writes into `dir` (created): overlay_left.png (the ROI in blue, the initial box in
// yellow, the fitted box in green, the dimensions), disparity_color.png and
// disparity.pfm (the disparity the points came from), cloud.ply (the filtered cloud with
// the fitted box's 8 corners and 12 edges).
void WriteRobustDebug(const std::string& dir, const StereoInput& input, const Measurement& m,
                      const RobustDetails& details);

}  // namespace stepover::pipeline
