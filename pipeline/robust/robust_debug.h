#pragma once
// --debug DIR for the robust method: the fitted box (and the initial one) drawn into
// the left image, the SGBM disparity as a colour map, the cloud with the box as PLY.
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

// Writes DIR/robust_box_left.png, DIR/robust_disparity.png, DIR/robust_cloud_box.ply.
void WriteRobustDebug(const std::string& dir, const StereoInput& input, const Measurement& m,
                      const RobustDetails& details);

}  // namespace stepover::pipeline
