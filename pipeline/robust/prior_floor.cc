#include "pipeline/robust/prior_floor.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Dense>

#include "core/error.h"
#include "core/stats.h"

namespace stepover::pipeline {

void PriorFloorOptions::Check() const {
  STEPOVER_CHECK_GT(gate_sigmas, 0.0);
  STEPOVER_CHECK_GE(min_gate, 0.0);
  STEPOVER_CHECK_GT(tukey_c, 0.0);
  STEPOVER_CHECK_GT(min_scale, 0.0);
  STEPOVER_CHECK_GE(iterations, 1);
  STEPOVER_CHECK_GE(max_points, 1);
  STEPOVER_CHECK_GE(min_points, 3);
  STEPOVER_CHECK_GT(max_gate_fraction, 0.0);
  STEPOVER_CHECK_GT(max_noise_px, 0.0);
  STEPOVER_CHECK_GE(disparity_sigma_px, 0.0);
  STEPOVER_CHECK_GT(min_point_sigma, 0.0);
}

double PriorFloorResult::HeightSigmaAt(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d j(e1.dot(x), e2.dot(x), 1.0);
  return std::sqrt(std::max(0.0, j.dot(covariance * j)));
}

nlohmann::json PriorFloorResult::Figures() const {
  nlohmann::json j = {{"applied", applied},
                      {"gated", gated},
                      {"weight", weight},
                      {"scale", scale},
                      {"gate", gate},
                      {"gate_fraction", gate_fraction},
                      {"height_shift", height_shift},
                      {"tilt_shift_deg", tilt_shift_deg},
                      {"shift_sigmas", shift_sigmas},
                      {"sigma_camera_height", std::sqrt(std::max(0.0, covariance(2, 2)))},  // at the camera's foot
                      {"plane", {plane.n.x(), plane.n.y(), plane.n.z(), plane.d}}};
  if (!reason.empty()) j["reason"] = reason;
  return j;
}

PriorFloorResult RefineFloorWithPrior(const std::vector<Eigen::Vector3d>& points, const Plane& prior,
                                      double sigma_height, double sigma_tilt, double focal_baseline,
                                      double correlated_points, const PriorFloorOptions& options) {
  options.Check();
  STEPOVER_CHECK_GT(sigma_height, 0.0);
  STEPOVER_CHECK_GT(sigma_tilt, 0.0);
  STEPOVER_CHECK_GE(correlated_points, 1.0);
  PriorFloorResult res;
  const Eigen::Vector3d n0 = prior.n.normalized();
  res.plane = {n0, prior.d};
  // e1 along the camera's x across the normal, e2 completing the pair.
  Eigen::Vector3d e1 = Eigen::Vector3d::UnitX() - n0 * n0.x();
  if (e1.norm() < 1e-6) e1 = Eigen::Vector3d::UnitZ() - n0 * n0.z();
  e1.normalize();
  res.e1 = e1;
  res.e2 = n0.cross(e1).normalized();
  Eigen::Matrix3d prior_info = Eigen::Matrix3d::Zero();
  prior_info(0, 0) = prior_info(1, 1) = 1.0 / (sigma_tilt * sigma_tilt);
  prior_info(2, 2) = 1.0 / (sigma_height * sigma_height);
  res.covariance = prior_info.inverse();

  // The points in the gate: their prior heights h0, Jacobians (e1.X, e2.X, 1) and
  // disparity-noise height sigmas.
  std::vector<double> h0, sig, gates;
  std::vector<Eigen::Vector3d> J;
  const size_t step = std::max<size_t>(1, (points.size() + options.max_points - 1) / options.max_points);
  for (size_t i = 0; i < points.size(); i += step) {
    const Eigen::Vector3d& x = points[i];
    const double h = n0.dot(x) + prior.d;
    const double r = (x - n0 * n0.dot(x)).norm();  // in-plane distance from the camera's foot
    // A floor point's height moves with its depth Z as |n.X| / Z, and sigma_Z = Z^2 sigma_d / (f B).
    const double noise =
        focal_baseline > 0 ? std::abs(n0.dot(x) * x.z()) * options.disparity_sigma_px / focal_baseline : 0.0;
    const double gate =
        std::max(options.min_gate, options.gate_sigmas * std::hypot(std::hypot(sigma_height, r * sigma_tilt), noise));
    if (!(std::abs(h) <= gate)) continue;
    h0.push_back(h);
    sig.push_back(std::max(options.min_point_sigma, noise));
    gates.push_back(gate);
    J.emplace_back(e1.dot(x), res.e2.dot(x), 1.0);
  }
  res.gated = static_cast<int>(h0.size());
  if (res.gated < options.min_points) {
    res.reason = "only " + std::to_string(res.gated) + " points near the believed floor (< " +
                 std::to_string(options.min_points) + "): calib.yml's floor as it stands";
    return res;
  }

  // Start from the prior moved to the gated points' median height, then IRLS on the
  // residuals in units of each point's sigma, times a robust scale (the matcher's noise
  // against the model's).
  Eigen::Vector3d theta(0, 0, -Median(h0));
  std::vector<double> r(h0.size()), z(h0.size()), frac(h0.size());
  Eigen::Matrix3d A = prior_info;
  for (int it = 0; it < options.iterations; ++it) {
    for (size_t i = 0; i < h0.size(); ++i) {
      r[i] = h0[i] + J[i].dot(theta);
      z[i] = std::abs(r[i]) / sig[i];
    }
    res.scale = std::max(options.min_scale, 1.4826 * Median(z));
    const double c = options.tukey_c * res.scale;
    A = prior_info;
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    res.weight = 0;
    for (size_t i = 0; i < h0.size(); ++i) {
      const double u = r[i] / (c * sig[i]);
      const double w = std::abs(u) < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
      if (w == 0) continue;
      res.weight += w;
      const double info = w / (res.scale * res.scale * sig[i] * sig[i] * correlated_points);
      A += info * J[i] * J[i].transpose();
      b -= info * h0[i] * J[i];
    }
    theta = A.ldlt().solve(b);
  }
  for (size_t i = 0; i < h0.size(); ++i) frac[i] = std::abs(h0[i] + J[i].dot(theta)) / gates[i];
  res.gate = Median(gates);
  res.gate_fraction = Median(frac);
  // The prior stands, for this reason (printf-formatted).
  auto stands = [&res](const char* format, auto... args) {
    char why[200];
    std::snprintf(why, sizeof why, format, args...);
    res.reason = std::string(why) + ": calib.yml's floor as it stands";
    return res;
  };
  if (res.gate_fraction > options.max_gate_fraction)
    return stands("the points near the believed floor do not make a plane (their median residual is %.2f of the "
                  "gate, max %.2f; a median gate of %.0f mm)",
                  res.gate_fraction, options.max_gate_fraction, 1000 * res.gate);
  if (focal_baseline > 0 && res.scale * options.disparity_sigma_px > options.max_noise_px)
    return stands("the points near the believed floor scatter like mismatches (%.1f px in disparity, max %.1f)",
                  res.scale * options.disparity_sigma_px, options.max_noise_px);
  const Eigen::Vector3d n = n0 + theta(0) * e1 + theta(1) * res.e2;
  const double norm = n.norm(), d = (prior.d + theta(2)) / norm;
  if (!(n.allFinite() && std::isfinite(d) && norm > 0)) {
    res.reason = "the refinement gave a non-finite plane: calib.yml's floor as it stands";
    return res;
  }
  res.applied = true;
  res.shift_sigmas = std::sqrt(std::max(0.0, theta.dot(prior_info * theta)));
  res.covariance = A.inverse();
  res.plane = {n / norm, d};
  res.height_shift = d - prior.d;
  res.tilt_shift_deg = Rad2Deg(std::acos(std::clamp(res.plane.n.dot(n0), -1.0, 1.0)));
  return res;
}

}  // namespace stepover::pipeline
