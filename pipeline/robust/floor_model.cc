#include "pipeline/robust/floor_model.h"

#include <algorithm>
#include <cmath>

#include <ceres/ceres.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "core/error.h"
#include "core/stage_timer.h"
#include "core/stats.h"

namespace stepover::pipeline {

void FloorPriorSigmas::Check() const {
  STEPOVER_CHECK_GE(height, 0.0);
  STEPOVER_CHECK_GE(pitch_deg, 0.0);
  STEPOVER_CHECK_GE(roll_deg, 0.0);
}

void FloorMapOptions::Check() const {
  STEPOVER_CHECK_GT(gate_sigmas, 0.0);
  STEPOVER_CHECK_GE(gate_px, 0.0);
  STEPOVER_CHECK_GT(loss_scale_px, 0.0);
  STEPOVER_CHECK_GE(max_samples, min_samples);
  STEPOVER_CHECK_GE(min_samples, 3);
  STEPOVER_CHECK_GE(rounds, 1);
  STEPOVER_CHECK_GE(correlated_samples, 1.0);
}

FloorModel FloorModel::FromPlane(const Plane& plane, const StereoCalib& calib) {
  FloorModel m;
  m.fx = calib.f();
  m.fy = calib.P1(1, 1);
  m.cx = calib.cx();
  m.cy = calib.cy();
  m.fx_b = calib.f() * calib.baseline();
  m.theta = -m.fx_b * plane.n / plane.d;
  return m;
}

double FloorModel::DisparitySigma(double u, double v) const {
  const Eigen::Vector3d r = Ray(u, v);
  return std::sqrt(std::max(0.0, r.dot(cov * r)));
}

Plane FloorModel::ToPlane() const {
  Plane p;
  const double t = theta.norm();
  p.n = -theta / t;
  p.d = fx_b / t;
  return p;
}

bool BelievedFloor(const StereoCalib& calib, Plane* plane) {
  if (!calib.floor_plane) return false;
  const cv::Vec4d& fp = *calib.floor_plane;
  const Eigen::Vector3d n(fp[0], fp[1], fp[2]);
  if (!(n.norm() > 0) || !(fp[3] > 0)) return false;
  plane->n = n.normalized();
  plane->d = fp[3];
  return true;
}

MatchingWindow MatchingWindowOf(const FloorModel& f, int W, int H, double max_obstacle_height,
                                double max_disparity_frac, int horizon_margin_px) {
  MatchingWindow w;
  w.max_disparity = static_cast<int>(max_disparity_frac * W);
  if (max_obstacle_height < f.CameraHeight()) {
    // The horizon: the first row whose floor disparity is positive at either end.
    for (w.first_row = 0; w.first_row < H; ++w.first_row)
      if (std::max(f.Disparity(0, w.first_row), f.Disparity(W - 1, w.first_row)) > 0) break;
    w.first_row = std::max(0, w.first_row - horizon_margin_px);
  }
  // The obstacle's foot is no nearer than the nearest floor in view; its top, height x
  // n.z nearer in depth (n: the floor's up normal in the camera frame, n.z < 0 when the
  // camera looks down).
  w.floor_disparity_bottom = std::max(f.Disparity(0, H - 1), f.Disparity(W - 1, H - 1));
  if (w.floor_disparity_bottom > 0) {
    const double z_floor = f.fx_b / w.floor_disparity_bottom;
    const double z_top = std::max(0.25 * z_floor, z_floor + max_obstacle_height * f.ToPlane().n.z());
    w.max_disparity = std::min(w.max_disparity, static_cast<int>(std::ceil(1.05 * f.fx_b / z_top)) + 8);
  }
  return w;
}

Eigen::Matrix3d PriorCovariance(const Plane& believed, const StereoCalib& calib, const FloorPriorSigmas& s) {
  s.Check();
  const FloorModel m = FloorModel::FromPlane(believed, calib);
  const double h = believed.d, k = m.fx_b / h;
  const Eigen::Vector3d n = believed.n;
  // theta = -fB n / h: a pitch turns n about the camera's x axis, a roll about its z axis,
  // a height error scales it.
  Eigen::Matrix3d J;
  J.col(0) = -k * Eigen::Vector3d::UnitX().cross(n) * Deg2Rad(1.0);
  J.col(1) = -k * Eigen::Vector3d::UnitZ().cross(n) * Deg2Rad(1.0);
  J.col(2) = k / h * n;
  // Floors under the sigmas keep the covariance positive definite (an "exact" prior is
  // still a belief: 0.1 mm, 0.01 deg).
  const Eigen::Vector3d var(std::pow(std::max(s.pitch_deg, 0.01), 2), std::pow(std::max(s.roll_deg, 0.01), 2),
                            std::pow(std::max(s.height, 1e-4), 2));
  return J * var.asDiagonal() * J.transpose();
}

nlohmann::json FloorMapResult::Figures() const {
  const Plane p = model.ToPlane();
  nlohmann::json j = {{"fitted", fitted},
                      {"candidates", candidates},
                      {"inliers", inliers},
                      {"residual_sigma_px", residual_sigma_px},
                      {"camera_height", model.CameraHeight()},
                      {"camera_height_sigma", height_sigma},
                      {"height_change", height_change},
                      {"angle_change_deg", angle_change_deg},
                      {"plane", {p.n.x(), p.n.y(), p.n.z(), p.d}}};
  if (!reason.empty()) j["reason"] = reason;
  return j;
}

namespace {

// (d - theta . r) / sigma, times 1 / sqrt(correlated samples).
class DisparityResidual final : public ceres::SizedCostFunction<1, 3> {
 public:
  DisparityResidual(const Eigen::Vector3d& r, double d, double scale) : r_(r), d_(d), s_(scale) {}
  bool Evaluate(double const* const* p, double* res, double** jac) const override {
    res[0] = s_ * (d_ - (r_.x() * p[0][0] + r_.y() * p[0][1] + r_.z() * p[0][2]));
    if (jac && jac[0])
      for (int k = 0; k < 3; ++k) jac[0][k] = -s_ * r_[k];
    return true;
  }

 private:
  Eigen::Vector3d r_;
  double d_, s_;
};

// L (theta - theta0), L^T L = the prior's information.
class PriorResidual final : public ceres::SizedCostFunction<3, 3> {
 public:
  PriorResidual(const Eigen::Vector3d& theta0, const Eigen::Matrix3d& L) : t0_(theta0), L_(L) {}
  bool Evaluate(double const* const* p, double* res, double** jac) const override {
    const Eigen::Vector3d e = L_ * (Eigen::Map<const Eigen::Vector3d>(p[0]) - t0_);
    for (int k = 0; k < 3; ++k) res[k] = e[k];
    if (jac && jac[0])
      for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) jac[0][i * 3 + k] = L_(i, k);
    return true;
  }

 private:
  Eigen::Vector3d t0_;
  Eigen::Matrix3d L_;
};

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return Rad2Deg(std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)));
}

}  // namespace

FloorMapResult FitFloorMap(const std::vector<FloorSample>& samples, const FloorModel& prior,
                           const FloorMapOptions& options) {
  options.Check();
  StageTimer timer;
  FloorMapResult res;
  res.prior = prior;
  res.model = prior;
  const size_t step = std::max<size_t>(1, (samples.size() + options.max_samples - 1) / options.max_samples);
  std::vector<const FloorSample*> pool;
  for (size_t i = 0; i < samples.size(); i += step) pool.push_back(&samples[i]);

  // The prior's information, whitened: L^T L = cov^-1.
  const Eigen::Matrix3d info = prior.cov.inverse();
  const Eigen::Matrix3d L = Eigen::LLT<Eigen::Matrix3d>(info).matrixU();

  FloorModel cur = prior;
  double sigma_d = options.loss_scale_px;
  std::vector<const FloorSample*> in;
  for (int round = 0; round < options.rounds; ++round) {
    // Gate around the current model: its own uncertainty there plus the matcher's noise.
    in.clear();
    std::vector<double> resid;
    for (const FloorSample* s : pool) {
      const double e = s->d - cur.Disparity(s->u, s->v);
      const double g = options.gate_sigmas * std::hypot(cur.DisparitySigma(s->u, s->v), round ? sigma_d : 0.0) +
                       options.gate_px;
      if (std::abs(e) <= g) in.push_back(s), resid.push_back(e);
    }
    if (round == 0) res.candidates = static_cast<int>(in.size());
    if (static_cast<int>(in.size()) < options.min_samples) {
      if (round == 0) {
        res.reason = "too few floor samples within the prior's gate (" + std::to_string(in.size()) + " of " +
                     std::to_string(pool.size()) + "): the prior stands";
        res.ms = timer.ms();
        return res;
      }
      break;
    }
    // The matcher's noise: a robust spread of the residuals about their median.
    const double med = Median(resid);
    for (double& e : resid) e = std::abs(e - med);
    sigma_d = std::max(0.02, 1.4826 * Median(resid));

    Eigen::Vector3d theta = cur.theta;
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    const double scale = 1.0 / (sigma_d * std::sqrt(options.correlated_samples));
    for (const FloorSample* s : in)
      problem.AddResidualBlock(new DisparityResidual(cur.Ray(s->u, s->v), s->d, scale),
                               new ceres::CauchyLoss(options.loss_scale_px * scale), theta.data());
    problem.AddResidualBlock(new PriorResidual(prior.theta, L), nullptr, theta.data());
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = 30;
    so.num_threads = 1;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    if (!theta.allFinite() || theta.norm() <= 0) break;
    cur.theta = theta;
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    ceres::Covariance cov(co);
    const std::vector<std::pair<const double*, const double*>> blocks = {{theta.data(), theta.data()}};
    if (cov.Compute(blocks, &problem)) {
      Eigen::Matrix<double, 3, 3, Eigen::RowMajor> C;
      cov.GetCovarianceBlock(theta.data(), theta.data(), C.data());
      cur.cov = C;
    }
    res.fitted = true;
    res.inliers = static_cast<int>(in.size());
  }
  res.model = cur;
  res.residual_sigma_px = sigma_d;
  res.height_change = cur.CameraHeight() - prior.CameraHeight();
  res.angle_change_deg = AngleDeg(cur.theta, prior.theta);
  // sigma of h = fB / |theta|: dh = -h / |theta| * (theta / |theta|) . dtheta.
  const Eigen::Vector3d g = -cur.CameraHeight() / cur.theta.squaredNorm() * cur.theta;
  res.height_sigma = std::sqrt(std::max(0.0, g.dot(cur.cov * g)));
  res.ms = timer.ms();
  return res;
}

}  // namespace stepover::pipeline
