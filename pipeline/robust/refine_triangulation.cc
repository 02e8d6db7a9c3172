#include "pipeline/robust/refine_triangulation.h"

#include <algorithm>
#include <cmath>

#include <ceres/ceres.h>
#include <Eigen/Dense>

#include "core/error.h"
#include "core/stage_timer.h"
#include "pipeline/paper/triangulation.h"

namespace stepover::pipeline {

void RefineTriangulationOptions::Check() const {
  STEPOVER_CHECK_GT(max_iterations, 0);
  STEPOVER_CHECK_GE(huber_px, 0);
}

nlohmann::json RefineTriangulationResult::Figures() const {
  return {{"points", points},
          {"rms_linear_px", rms_linear_px},
          {"rms_refined_px", rms_refined_px},
          {"mean_shift_mm", mean_shift_mm},
          {"max_shift_mm", max_shift_mm},
          {"linear_vs_closed_form_mm", linear_vs_closed_form_mm}};
}

namespace {
struct ReprojectionCost {
  ReprojectionCost(const cv::Matx34d& P, const Eigen::Vector2d& x) : P_(P), x_(x) {}
  template <typename T>
  bool operator()(const T* X, T* r) const {
    T h[3];
    for (int i = 0; i < 3; ++i) h[i] = T(P_(i, 0)) * X[0] + T(P_(i, 1)) * X[1] + T(P_(i, 2)) * X[2] + T(P_(i, 3));
    r[0] = h[0] / h[2] - T(x_.x());
    r[1] = h[1] / h[2] - T(x_.y());
    return true;
  }
  cv::Matx34d P_;
  Eigen::Vector2d x_;
};

double Reprojection2(const cv::Matx34d& P, const Eigen::Vector3d& X, const Eigen::Vector2d& x) {
  double r[2];
  ReprojectionCost(P, x)(X.data(), r);
  return r[0] * r[0] + r[1] * r[1];
}
}  // namespace

RefineTriangulationResult RefineTriangulation(RawPoints* points, const StereoCalib& calib,
                                              const RefineTriangulationOptions& options) {
  options.Check();
  StageTimer timer;
  RefineTriangulationResult res;
  const size_t n = points->size();
  res.points = static_cast<int>(n);
  if (n == 0) {
    res.ms = timer.ms();
    return res;
  }
  std::vector<Eigen::Vector3d> X(n);
  std::vector<Eigen::Vector2d> xl(n), xr(n);
  double ss_lin = 0;
  for (size_t i = 0; i < n; ++i) {
    const cv::Vec3f& m = points->uvd[i];
    xl[i] = Eigen::Vector2d(m[0], m[1]);
    xr[i] = Eigen::Vector2d(double(m[0]) - double(m[2]), m[1]);  // in double: float rounding is 1e-7 m
    X[i] = TriangulateLinear(calib.P1, calib.P2, cv::Point2d(xl[i].x(), xl[i].y()),  // the paper's eqs. 9-12
                             cv::Point2d(xr[i].x(), xr[i].y()));
    res.linear_vs_closed_form_mm = std::max(res.linear_vs_closed_form_mm, 1000 * (X[i] - points->xyz[i]).norm());
    ss_lin += Reprojection2(calib.P1, X[i], xl[i]) + Reprojection2(calib.P2, X[i], xr[i]);
  }
  res.rms_linear_px = std::sqrt(ss_lin / (4.0 * n));
  const std::vector<Eigen::Vector3d> linear = X;

  // Independent 3-parameter blocks: one problem, block-diagonal normal equations.
  ceres::Problem::Options po;
  ceres::Problem problem(po);
  for (size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 2; ++c) {
      ceres::LossFunction* loss = options.huber_px > 0 ? new ceres::HuberLoss(options.huber_px) : nullptr;
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 3>(
                                   new ReprojectionCost(c == 0 ? calib.P1 : calib.P2, c == 0 ? xl[i] : xr[i])),
                               loss, X[i].data());
    }
  }
  ceres::Solver::Options so;
  so.linear_solver_type =
      ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE) ||
              ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::EIGEN_SPARSE)
          ? ceres::SPARSE_NORMAL_CHOLESKY
          : ceres::ITERATIVE_SCHUR;
  so.max_num_iterations = options.max_iterations;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);

  double ss_ref = 0, shift_sum = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!X[i].allFinite()) X[i] = linear[i];
    ss_ref += Reprojection2(calib.P1, X[i], xl[i]) + Reprojection2(calib.P2, X[i], xr[i]);
    const double s = 1000 * (X[i] - linear[i]).norm();
    shift_sum += s;
    res.max_shift_mm = std::max(res.max_shift_mm, s);
    points->xyz[i] = X[i];
  }
  res.rms_refined_px = std::sqrt(ss_ref / (4.0 * n));
  res.mean_shift_mm = shift_sum / n;
  res.ms = timer.ms();
  return res;
}

}  // namespace stepover::pipeline
