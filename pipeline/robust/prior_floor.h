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
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/geometry.h"

namespace stepover::pipeline {

struct PriorFloorOptions {
  // A point takes part when within gate_sigmas of the prior's height sigma at its place
  // (hypot(sigma_height, distance x sigma_tilt)), at least min_gate (m), of the prior floor.
  double gate_sigmas = 3.0;
  double min_gate = 0.01;
  // Tukey biweight at tukey_c robust scales; the scale is the points' MAD about the
  // current plane, at least min_scale (m).
  double tukey_c = 4.685;
  double min_scale = 0.001;
  int iterations = 8;
  // Points that do not form a plane (uniform noise in the gate has a robust scale of
  // 0.74 gate): a scale over this fraction of the gated points' median gate leaves the
  // prior alone. Else such points, many and all "near", would outweigh the belief.
  double max_scale_to_gate = 0.3;
  // A posterior further from the belief than this many of its sigmas (the Mahalanobis
  // distance of the change in height and tilt under the prior) leaves the prior as it
  // stands, as a RANSAC fit that far is refused (0: no limit). Off: at 3 the broad tune
  // half did not change (no update went that far there); on the test half it undid
  // r470's lean onto a weakly textured floor (height 24 -> 0.6 mm) but also the updates of
  // r038 and r065, whose beliefs were off by 4.4 and 2.3 of their stated tilt sigmas
  // (r038: W 0.0 -> 98 mm, H 1.4 -> 39 mm). A belief's sigma is itself a belief.
  double max_shift_sigmas = 0.0;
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
  double scale = 0;         // robust scale of their heights (m)
  double gate = 0;          // the gated points' median gate (m)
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
// `sigma_height` (m) and `sigma_tilt` (rad): its stated 1-sigma; `correlated_points`:
// how many neighbouring points count as one observation (they share matching windows).
PriorFloorResult RefineFloorWithPrior(const std::vector<Eigen::Vector3d>& points, const Plane& prior,
                                      double sigma_height, double sigma_tilt, double correlated_points,
                                      const PriorFloorOptions& options);

}  // namespace stepover::pipeline
