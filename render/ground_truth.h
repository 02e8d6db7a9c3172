#pragma once
// Exact ground truth of a rendered pair (issue 2, item 5): disparity from depth,
// the calibration of the ideal rig, and truth.json.
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/calib.h"
#include "render/scene.h"

namespace stepover::render {

// d = f B / Z for finite Z > 0, inf elsewhere (the rig has doffs = 0).
cv::Mat DisparityFromDepth(const cv::Mat& depth, double f, double baseline);

// The ideal rectified rig of the scene, with camera_height (left optical centre
// above the floor) and floor_plane (the floor in the left camera frame).
StereoCalib SceneCalib(const Scene& scene);

// Middlebury ndisp: the smallest multiple of 16 above the largest finite disparity (>= 16).
int NdispFor(const cv::Mat& disp0, const cv::Mat& disp1);

// Index into scene.boxes of the box nearest the left camera (horizontal distance
// to its footprint centre), -1 when there is none.
int NearestBox(const Scene& scene);

// truth.json (contract): scene, boxes[] (length >= width, height, center [x, y, z]
// of the box's middle, yaw of the length axis in (-90, 90], corners_world,
// corners_left, extent_along_walk, distance_ahead), floor_plane_left, camera_height,
// decision (for the nearest box; crossable with zeros when there is no box).
nlohmann::json TruthJson(const Scene& scene, const StereoCalib& calib);

}  // namespace stepover::render
