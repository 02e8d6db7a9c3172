#pragma once
// What both methods' `measure --debug DIR` folders hold under the same names, and the
// writers they share:
//   overlay_left.png     the left image with what the method found drawn on it
//   disparity_color.png  the dense disparity as a colour map (black = none)
//   disparity.pfm        the same disparity as values (inf = none)
//   cloud.ply            the 3-D points, left camera frame, metres, coloured from the left image
// (each method adds its own: pipeline/paper/paper_debug.h, pipeline/robust/robust_debug.h).
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace stepover::pipeline {

inline constexpr const char* kDebugOverlay = "overlay_left.png";
inline constexpr const char* kDebugDisparityColor = "disparity_color.png";
inline constexpr const char* kDebugDisparity = "disparity.pfm";
inline constexpr const char* kDebugCloud = "cloud.ply";

// A colour map (turbo) of a CV_32F disparity, scaled to its finite range; black where
// it is not finite.
cv::Mat DisparityColorMap(const cv::Mat& disparity);

// DIR/disparity_color.png and DIR/disparity.pfm.
void WriteDisparityDebug(const std::string& dir, const cv::Mat& disparity);

// An ASCII PLY of points with their colours (BGR), plus optional extra points (in
// `extra_bgr`) and edges between those (e.g. a fitted box), atomically. `comment` goes
// into the header.
void WritePly(const std::string& path, const std::string& comment, const std::vector<Eigen::Vector3d>& xyz,
              const std::vector<cv::Vec3b>& bgr, const std::vector<Eigen::Vector3d>& extra_points = {},
              const std::vector<std::pair<int, int>>& extra_edges = {}, const cv::Vec3b& extra_bgr = {0, 255, 0});

}  // namespace stepover::pipeline
