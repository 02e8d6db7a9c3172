#include "pipeline/robust/floor_fit.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <Eigen/Eigenvalues>

#include "core/error.h"
#include "core/stage_timer.h"
#include "pipeline/robust/robust_pcl.h"

namespace stepover::pipeline {

void FloorFitOptions::Check() const {
  STEPOVER_CHECK_GT(distance_threshold, 0);
  STEPOVER_CHECK_GT(max_iterations, 0);
  STEPOVER_CHECK_GT(max_tilt_deg, 0);
  STEPOVER_CHECK_LE(max_tilt_deg, 90);
  STEPOVER_CHECK_GE(min_inliers, 3);
  STEPOVER_CHECK_GE(refit_rounds, 0);
  STEPOVER_CHECK_GT(refit_sigma, 0);
  STEPOVER_CHECK_GE(min_minor_spread, 0);
  STEPOVER_CHECK_GE(max_prior_angle_deg, 0);
  STEPOVER_CHECK_GE(max_prior_height, 0);
}

nlohmann::json FloorFitResult::Figures() const {
  nlohmann::json j = {{"ok", ok}, {"inliers", inliers}, {"rms", rms},
                      {"minor_spread", minor_spread}, {"major_spread", major_spread}, {"camera_height", camera_height},
                      {"pitch_deg", pitch_deg}, {"roll_deg", roll_deg},
                      {"plane", {plane.n.x(), plane.n.y(), plane.n.z(), plane.d}}};
  if (!reason.empty()) j["reason"] = reason;
  if (calib_camera_height) j["calib_camera_height"] = *calib_camera_height;
  if (height_difference) j["height_difference"] = *height_difference;
  if (normal_angle_deg) j["normal_angle_deg"] = *normal_angle_deg;
  if (pitch_difference_deg) j["pitch_difference_deg"] = *pitch_difference_deg;
  return j;
}

void PitchRollFromFloor(const Eigen::Vector3d& n, double* pitch_deg, double* roll_deg) {
  // Up in camera coordinates is n; the optical axis (0,0,1) is below the horizon by
  // asin(-n.z); roll turns the image's "up" (-y) away from n in the x-y plane.
  *pitch_deg = Rad2Deg(std::asin(std::clamp(-n.z(), -1.0, 1.0)));
  *roll_deg = Rad2Deg(std::atan2(n.x(), -n.y()));
}

namespace {
// Scatter of `pts` about their mean (sum of outer products; not divided by the count).
Eigen::Matrix3d Scatter(const std::vector<Eigen::Vector3d>& pts, Eigen::Vector3d* mean_out) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) C += (p - mean) * (p - mean).transpose();
  if (mean_out) *mean_out = mean;
  return C;
}

// Least-squares plane through `pts` (smallest eigenvector of the scatter), normal up.
Plane FitPlaneLsq(const std::vector<Eigen::Vector3d>& pts) {
  Eigen::Vector3d mean;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(Scatter(pts, &mean));
  Plane pl;
  pl.n = es.eigenvectors().col(0).normalized();
  pl.d = -pl.n.dot(mean);
  if (pl.d < 0) pl.n = -pl.n, pl.d = -pl.d;  // the camera (origin) is on the up side
  return pl;
}

// Standard deviations of `pts` along the two largest principal axes (minor, major).
void InPlaneSpread(const std::vector<Eigen::Vector3d>& pts, double* minor, double* major) {
  const Eigen::Vector3d ev =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(Scatter(pts, nullptr) / static_cast<double>(pts.size()),
                                                     Eigen::EigenvaluesOnly)
          .eigenvalues();
  *minor = std::sqrt(std::max(0.0, ev(1)));
  *major = std::sqrt(std::max(0.0, ev(2)));
}
}  // namespace

FloorFitResult FitFloor(const Cloud& cloud, const StereoCalib& calib, const FloorFitOptions& options) {
  options.Check();
  StageTimer timer;
  FloorFitResult res;
  if (static_cast<int>(cloud.size()) < options.min_inliers) {
    res.reason = "too few points for a floor (" + std::to_string(cloud.size()) + ")";
    res.ms = timer.ms();
    return res;
  }
  std::vector<float> coefficients;
  int inliers = 0;
  RobustPcl().ransac_floor(cloud.xyz, options, &coefficients, &inliers);
  if (inliers < options.min_inliers || coefficients.size() != 4) {
    res.reason = "no floor plane found (" + std::to_string(inliers) + " RANSAC inliers)";
    res.ms = timer.ms();
    return res;
  }
  Plane pl;
  pl.n = Eigen::Vector3d(coefficients[0], coefficients[1], coefficients[2]);
  const double nn = pl.n.norm();
  pl.n /= nn;
  pl.d = coefficients[3] / nn;
  if (pl.d < 0) pl.n = -pl.n, pl.d = -pl.d;

  // Least-squares refits on the points near the plane (trims RANSAC's hard band).
  double thr = options.distance_threshold;
  std::vector<Eigen::Vector3d> sel;
  for (int round = 0; round <= options.refit_rounds; ++round) {
    sel.clear();
    for (const auto& p : cloud.xyz)
      if (std::abs(pl.SignedDistance(p)) < thr) sel.push_back(p);
    if (static_cast<int>(sel.size()) < options.min_inliers) break;
    pl = FitPlaneLsq(sel);
    double ss = 0;
    for (const auto& p : sel) ss += pl.SignedDistance(p) * pl.SignedDistance(p);
    res.rms = std::sqrt(ss / sel.size());
    thr = std::min(options.distance_threshold, std::max(1e-4, options.refit_sigma * res.rms));
  }
  res.ok = true;
  res.plane = pl;
  res.inliers = static_cast<int>(sel.size());
  if (!sel.empty()) InPlaneSpread(sel, &res.minor_spread, &res.major_spread);
  res.camera_height = pl.d;
  PitchRollFromFloor(pl.n, &res.pitch_deg, &res.roll_deg);
  if (calib.camera_height) {
    res.calib_camera_height = *calib.camera_height;
    res.height_difference = res.camera_height - *calib.camera_height;
  }
  if (calib.floor_plane) {
    Eigen::Vector3d n((*calib.floor_plane)[0], (*calib.floor_plane)[1], (*calib.floor_plane)[2]);
    if (n.norm() > 0) {
      n.normalize();
      res.normal_angle_deg = Rad2Deg(std::acos(std::clamp(n.dot(pl.n), -1.0, 1.0)));
      double p0, r0;
      PitchRollFromFloor(n, &p0, &r0);
      res.pitch_difference_deg = res.pitch_deg - p0;
      if (!calib.camera_height) res.height_difference = res.camera_height - (*calib.floor_plane)[3];
    }
  }
  auto mm = [](double m) { return std::to_string(static_cast<int>(std::lround(m * 1000))) + " mm"; };
  auto deg = [](double a) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f deg", a);
    return std::string(b);
  };
  if (res.minor_spread < options.min_minor_spread) {
    res.ok = false;
    res.reason = "floor points nearly collinear (in-plane spread " + mm(res.minor_spread) + " < " +
                 mm(options.min_minor_spread) + "): the plane is not determined";
  } else if (options.max_prior_angle_deg > 0 && res.normal_angle_deg &&
             *res.normal_angle_deg > options.max_prior_angle_deg) {
    res.ok = false;
    res.reason = "fitted floor tilted " + deg(*res.normal_angle_deg) + " from calib.yml's (max " +
                 deg(options.max_prior_angle_deg) + ")";
  } else if (options.max_prior_height > 0 && res.height_difference &&
             std::abs(*res.height_difference) > options.max_prior_height) {
    res.ok = false;
    res.reason = "fitted camera height " + mm(res.camera_height) + " is " + mm(std::abs(*res.height_difference)) +
                 " from calib.yml's (max " + mm(options.max_prior_height) + ")";
  }
  res.ms = timer.ms();
  return res;
}

}  // namespace stepover::pipeline
