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

// What the robot believes (scene key `prior`): the calibration with errors drawn from the
// prior's sigmas with the scene's seed: camera_height and floor_plane from a camera
// raised by dh and turned by (dpitch, droll); fx, fy and the baseline scaled when their
// sigmas are set (else the true rig's bytes). With no prior (or all sigmas 0), `truth`.
struct PriorDraw {
  double camera_height = 0;  // believed - true (m)
  double pitch = 0, roll = 0;  // believed - true (degrees)
  double focal_rel = 0, baseline_rel = 0;  // believed / true - 1
};
StereoCalib BelievedCalib(const Scene& scene, const StereoCalib& truth, PriorDraw* draw = nullptr);

// Middlebury ndisp: the smallest multiple of 16 above the largest finite disparity (>= 16).
int NdispFor(const cv::Mat& disp0, const cv::Mat& disp1);

// Index into scene.boxes of the box nearest the left camera (horizontal distance
// to its footprint centre), -1 when there is none.
int NearestBox(const Scene& scene);

// truth.json (contract): scene, boxes[] (length >= width, height, center [x, y, z]
// of the box's middle, yaw of the length axis in (-90, 90], corners_world,
// corners_left, extent_along_walk, distance_ahead), floor_plane_left, camera_height,
// decision (for the nearest box; crossable with zeros when there is no box).
// `calib` is the true rig's (SceneCalib).
nlohmann::json TruthJson(const Scene& scene, const StereoCalib& calib);
// truth.json's `calib_truth` (contract) and `prior_error` (the draw), for a perturbed calib.yml.
void AddCalibTruth(nlohmann::json& truth, const StereoCalib& true_calib, const PriorDraw& draw);

}  // namespace stepover::render
