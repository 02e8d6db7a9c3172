#pragma once
// calib.yml's floor as a prior the cloud updates (issue 12, item 3: "the prior used as a
// prior, not as the answer"). Where the RANSAC floor fit is refused (floor_fit.h: too few
// floor points, nearly collinear ones, a plane too far from the belief), the floor was
// calib.yml's as it stands, with its stated error. This is the maximum a posteriori
// plane instead: the cloud's points within a few prior sigmas of the believed floor pull
// its height and tilt, each point by a robust (Tukey) weight, and the belief holds them
// with its own sigmas. Few or degenerate points leave the prior nearly as it was (the
// prior term keeps the normal equations well posed); many move it to the data. The
// posterior covariance gives the floor's height sigma anywhere on it.
//
// Linearised about the prior plane (n0, d0): n = n0 + a e1 + b e2 (normalised), d = d0 + c,
// with e1, e2 an orthonormal pair across n0; a point X's height is then
// h0(X) + a e1.X + b e2.X + c. Prior sigmas of 1 deg move n by 0.017: the linearisation's
// error (second order) is under 0.2 mm at 1 m.
//
// floor_model.h's FitFloorMap is the same idea in disparity space, for the experimental
// geometry method (geometry_method.h), where it is the floor's first estimate. This one
// works on the robust method's cloud, where the RANSAC fit comes first, in closed form
// (no Ceres: it stays in this library's Ceres-free part), and adds the two tests the
// refused floors of the broad tune half needed: points that make no plane, and points
// scattered like mismatches, leave the belief as it stands.
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/geometry.h"

namespace stepover::pipeline {

struct PriorFloorOptions {
  // A point takes part when within gate_sigmas of its height's sigma (the prior's there,
  // hypot(sigma_height, in-plane distance x sigma_tilt), and the disparity noise's, for
  // disparity_sigma_px; at least min_gate, m) of the prior floor.
  double gate_sigmas = 3.0;
  double min_gate = 0.01;
  double disparity_sigma_px = 0.25;
  // Tukey biweight at tukey_c robust scales; residuals in units of each point's noise
  // sigma (at least min_point_sigma, m), the scale their MAD (at least min_scale).
  double tukey_c = 4.685;
  double min_point_sigma = 0.0005;
  double min_scale = 0.5;
  int iterations = 8;
  // Points that do not make a plane: uniform in the gate, a point's residual over its
  // gate has a median of 0.5; a floor of Gaussian noise filling its 3-sigma gate, 0.22.
  // Over max_gate_fraction the prior stands: else such points, many and all "near",
  // would outweigh the belief. (Before the gate took the points' own noise, a gate of the
  // prior's sigmas alone, this was a robust scale over 0.3 of the gate: it kept the prior
  // on 20 of the 48 refused floors of the broad tune half, and let broad r227's carpet,
  // whose matches scatter, move a poor prior 10 mm and the width 4 -> 278 mm at 0.9.) At
  // 0.35 it keeps 2 on the tune half, neither changed by the update.
  double max_gate_fraction = 0.35;
  // Points scattered like mismatches, not a measured surface: their robust scale, in
  // disparity, over max_noise_px (SGBM's left-right check allows 1 px) leaves the prior
  // too (with f B given). Broad tune r227, a carpet whose matches scatter 2.4 px: the
  // update moved a poor prior 12 mm and the width 4 -> 51 mm; the other 43 updates there
  // scatter 0.2-1.1 px (prior_update's scale x disparity_sigma_px in measurement.json).
  double max_noise_px = 1.5;
  // (Tried and not kept: the prior standing where the update would move it more than 3 of
  // its sigmas, the Mahalanobis distance shift_sigmas, as a RANSAC fit that far is refused.
  // The broad tune half did not change; on the test half it undid r470's lean onto a weakly
  // textured floor, H 24 -> 0.6 mm, but also the updates of r038 and r065, whose beliefs
  // were off by 4.4 and 2.3 of their stated tilt sigmas: r038 W 0.0 -> 98 mm.)
  int max_points = 20000;  // evenly subsampled beyond
  int min_points = 20;     // fewer in the gate: the prior alone
  void Check() const;
};

struct PriorFloorResult {
  bool applied = false;
  std::string reason;       // why not, when !applied
  Plane plane;              // the posterior floor (camera frame, n up)
  int gated = 0;            // points in the gate
  double weight = 0;        // their summed robust weights
  double scale = 0;         // robust scale of their residuals (in units of their noise sigmas; of the last iteration's start)
  double gate = 0;          // the gated points' median gate (m)
  double gate_fraction = 0; // the median of their residuals over their gates, at the solution
  double height_shift = 0;  // posterior d - prior d (m)
  double tilt_shift_deg = 0;  // angle between the posterior and prior normals
  double shift_sigmas = 0;    // the change's Mahalanobis distance under the prior
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // of (a, b, c)
  Eigen::Vector3d e1 = Eigen::Vector3d::UnitX(), e2 = Eigen::Vector3d::UnitZ();
  // The posterior floor's height 1-sigma at camera-frame point X (m).
  double HeightSigmaAt(const Eigen::Vector3d& x) const;
  nlohmann::json Figures() const;
};

// `points`: the cloud (left camera frame, m); `prior`: calib.yml's floor (n up);
// `sigma_height` (m) and `sigma_tilt` (rad): its stated 1-sigma; `focal_baseline`: f B
// (px m) for the points' noise (0: none); `correlated_points`: how many neighbouring
// points count as one observation (they share matching windows).
PriorFloorResult RefineFloorWithPrior(const std::vector<Eigen::Vector3d>& points, const Plane& prior,
                                      double sigma_height, double sigma_tilt, double focal_baseline,
                                      double correlated_points, const PriorFloorOptions& options);

}  // namespace stepover::pipeline
