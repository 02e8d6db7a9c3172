#pragma once
// The floor in disparity space. In a rectified rig a floor point seen at pixel (u, v) has
// disparity
//     d = theta . r(u, v),   r = ((u - cx) / fx, (v - cy) / fy, 1),   theta = -fx B n / h
// for the floor plane n.X + h = 0 in the left camera frame (n unit, pointing up, h the
// camera's height). The model is linear in theta, and disparity noise is about even over
// the image (depth noise grows with Z^2), so the floor is fitted here, by robust least
// squares on the disparities, with calib.yml's floor as a Gaussian prior on theta: a belief
// with error (sigmas of the camera's height, pitch and roll), not the answer. The same
// model gives each pixel's height above the floor from its disparity (the paper's eq. 8
// per pixel): PH = h (1 - dF / dP).
// Ceres stays in floor_model.cc.
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/calib.h"
#include "core/geometry.h"

namespace stepover::pipeline {

struct FloorModel {
  Eigen::Vector3d theta = Eigen::Vector3d::Zero();  // disparity-space plane (px)
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();    // its covariance (px^2)
  double fx_b = 0;                                  // fx * baseline (px m)
  double fx = 1, fy = 1, cx = 0, cy = 0;

  static FloorModel FromPlane(const Plane& plane, const StereoCalib& calib);
  Eigen::Vector3d Ray(double u, double v) const { return {(u - cx) / fx, (v - cy) / fy, 1.0}; }
  // The floor's disparity at a pixel (<= 0 above the horizon) and its 1-sigma.
  double Disparity(double u, double v) const { return theta.dot(Ray(u, v)); }
  double DisparitySigma(double u, double v) const;
  Plane ToPlane() const;              // n = -theta / |theta|, h = fx B / |theta|
  double CameraHeight() const { return fx_b / theta.norm(); }
  // Height (m) above the floor of the point seen at (u, v) with disparity d > 0.
  double Height(double u, double v, double d) const { return CameraHeight() * (1.0 - Disparity(u, v) / d); }
};

// calib.yml's floor (floor_plane) as a plane (n up, d = the camera's height); false when
// calib.yml has none (or an impossible one).
bool BelievedFloor(const StereoCalib& calib, Plane* plane);

// What the robot believes about its floor, with error (calib.yml's camera_height /
// floor_plane, and the sigmas of that belief).
struct FloorPriorSigmas {
  double height = 0.005;     // camera height (m)
  double pitch_deg = 0.5;    // about the camera's x axis
  double roll_deg = 0.5;     // about the optical axis
  void Check() const;
};

// The prior's covariance of theta (first order in the three errors).
Eigen::Matrix3d PriorCovariance(const Plane& believed, const StereoCalib& calib, const FloorPriorSigmas& sigmas);

struct FloorSample {
  float u = 0, v = 0, d = 0;  // pixel and disparity
};

struct FloorMapOptions {
  // Samples whose residual under the prior lies within gate_sigmas of the prior's own
  // disparity sigma there (plus gate_px) are floor candidates: points on an obstacle lie
  // above the floor (positive residual), outside the gate.
  double gate_sigmas = 3.0;
  double gate_px = 1.0;
  double loss_scale_px = 0.5;  // Cauchy scale of the disparity residuals (px)
  int max_samples = 6000;      // evenly subsampled beyond
  int min_samples = 200;       // fewer: the prior alone
  int rounds = 3;              // re-gating rounds around the current fit
  // Neighbouring disparities share a matching window: the covariance treats this many
  // samples as one independent observation.
  double correlated_samples = 9.0;
  void Check() const;
};

struct FloorMapResult {
  bool fitted = false;         // false: too few floor samples, the prior stands
  std::string reason;
  FloorModel model;            // posterior (or the prior)
  FloorModel prior;
  int candidates = 0, inliers = 0;
  double residual_sigma_px = 0;  // robust spread of the inliers' residuals (the matcher's noise)
  double height_change = 0;      // fitted minus prior camera height (m)
  double angle_change_deg = 0;   // between the fitted and the prior normal
  double height_sigma = 0;       // posterior 1-sigma of the camera height (m)
  double ms = 0;
  nlohmann::json Figures() const;
};

// Where a floor believed to be `prior` and the obstacles standing on it can appear in a
// `width` x `height` image: the rows from the horizon (less horizon_margin_px) down,
// unless an obstacle may be taller than the camera (then every row), and disparities up
// to the nearest top of an obstacle max_obstacle_height (m) tall standing on the nearest
// floor in view (the bottom row), +5 % and 8 px, at most max_disparity_frac of the width.
struct MatchingWindow {
  int first_row = 0;
  int max_disparity = 0;             // px
  double floor_disparity_bottom = 0; // the prior floor's largest disparity on the bottom row (px)
};
MatchingWindow MatchingWindowOf(const FloorModel& prior, int width, int height, double max_obstacle_height,
                                double max_disparity_frac, int horizon_margin_px);

// MAP floor from disparity samples (robust, Ceres) and the prior.
FloorMapResult FitFloorMap(const std::vector<FloorSample>& samples, const FloorModel& prior,
                           const FloorMapOptions& options);

}  // namespace stepover::pipeline
