#pragma once
// Renders a scene to a stereo pair with its exact ground truth, and writes the
// contract's output folder.
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/calib.h"
#include "render/scene.h"

namespace stepover::render {

struct RenderOptions {
  bool progress = true;  // progress on stderr for long renders
  // Threads come from the caller's core/threads.h ThreadLimit (TBB's global control).
  void Check() const {}  // every value is valid (what is rendered is the scene's, checked by ParseScene)
};

struct StereoPair {
  cv::Mat left, right;              // as the sensor delivers them: CV_8UC3 or CV_16UC3, BGR
  cv::Mat radiance_left, radiance_right;  // CV_32FC3 BGR linear radiance before the sensor (for tests)
  cv::Mat depth_left, depth_right;  // CV_32FC1 Z (m) along each optical axis, inf where nothing is hit
  cv::Mat disp0, disp1;             // CV_32FC1 disparity of left/right views, inf = unknown
  cv::Mat mask_left, mask_right;    // CV_16UC1: 0 floor, k for boxes[k-1], 65535 nothing
  cv::Mat occlusion_left;           // CV_8UC1: 255 where the left pixel is hidden from the right camera
  StereoCalib calib;                // calib.yml: what the robot believes (scene `prior`), camera_height, floor_plane
  StereoCalib calib_true;           // the true rig (= calib without a prior): ground truth only
  nlohmann::json truth;             // truth.json
  // The true rig for ground-truth computations (calib when calib_true was never set,
  // e.g. a pair assembled in code).
  const StereoCalib& TrueCalib() const { return calib_true.f() > 0 ? calib_true : calib; }
  double render_ms = 0;
};

StereoPair RenderStereoPair(const Scene& scene, const RenderOptions& options = {});

// Writes left.png, right.png, calib.yml, calib.txt, depth_left.exr, depth_right.exr,
// disp0.pfm, disp1.pfm, mask_left.png, mask_right.png, occlusion_left.png, robot.json
// (the scene's robot: what `measure` reads beside the pair), truth.json
// into `dir` (created), each atomically; truth.json last, so its presence marks a
// complete folder.
void WriteStereoPair(const std::string& dir, const StereoPair& pair);

}  // namespace stepover::render
