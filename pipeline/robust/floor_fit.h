#pragma once
// The floor fitted from the images (issue 4.3), not taken from calib.yml: a RANSAC
// plane (pcl::SACSegmentation) among the cloud's points whose normal is near the
// camera's "up", refined by least squares on its inliers. From it: the camera's
// height above the floor, its pitch and roll, and their difference from calib.yml's.
#include <optional>

#include <nlohmann/json.hpp>

#include "core/calib.h"
#include "core/geometry.h"
#include "pipeline/robust/point_cloud.h"

namespace stepover::pipeline {

struct FloorFitOptions {
  double distance_threshold = 0.004;  // RANSAC inlier distance (m)
  int max_iterations = 500;           // RANSAC iterations (seeded: deterministic)
  // The floor normal must lie within this angle of the camera's up axis (-y): keeps
  // RANSAC off a large box face. 60 deg allows pitch/roll up to 60 deg.
  double max_tilt_deg = 60.0;
  int min_inliers = 200;              // fewer: no floor
  // Least-squares refits on the points within refit_sigma * RMS of the plane.
  int refit_rounds = 2;
  double refit_sigma = 2.5;
  // Degeneracy: the inliers' spread (standard deviation) along their minor in-plane axis
  // must reach this, or the plane is free to turn about a line of points (a shadow edge,
  // a box's foot on a textureless floor) and the fit is refused. 3 cm (a patch about
  // 10 cm across): on a textureless floor a small box's top alone can make a plane
  // within calib.yml's tolerance (small_box_near untextured, over the full frame: 1.6 cm).
  double min_minor_spread = 0.03;  // m
  // Plausibility against calib.yml's floor, when it has one: a fit further than this
  // from it is refused (a box face or a degenerate set, not the floor). 0 = no check.
  double max_prior_angle_deg = 12.0;
  double max_prior_height = 0.06;  // m
  void Check() const;
};

struct FloorFitResult {
  bool ok = false;
  std::string reason;          // why not, when !ok
  Plane plane;                 // left camera frame, n up (towards the camera), n.X + d = 0
  double camera_height = 0;    // = d (m)
  double pitch_deg = 0;        // optical axis below the horizon (positive looking down)
  double roll_deg = 0;
  int inliers = 0;
  double rms = 0;              // RMS point-to-plane distance of the inliers (m)
  double minor_spread = 0, major_spread = 0;  // inliers' in-plane standard deviations (m)
  // Against calib.yml's camera_height / floor_plane, when it has them.
  std::optional<double> calib_camera_height, height_difference, normal_angle_deg, pitch_difference_deg;
  double ms = 0;
  nlohmann::json Figures() const;
};

FloorFitResult FitFloor(const Cloud& cloud, const StereoCalib& calib, const FloorFitOptions& options);

// Pitch (down positive) and roll (deg) of a camera over a floor with normal `n` (camera frame).
void PitchRollFromFloor(const Eigen::Vector3d& n, double* pitch_deg, double* roll_deg);

}  // namespace stepover::pipeline
