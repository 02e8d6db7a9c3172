#include "pipeline/paper/triangulation.h"

#include <cmath>

#include <Eigen/Dense>

#include "core/error.h"
#include "core/image_area.h"
#include "core/stage_timer.h"

namespace stepover::pipeline {

void TriangulationOptions::Check() const {
  STEPOVER_CHECK_GE(stride, 1);
  STEPOVER_CHECK_GE(min_disparity, 0);
}

nlohmann::json TriangulationResult::Figures() const {
  return {{"points", points.size()}, {"mean_residual_px", mean_residual_px}};
}

namespace {
// The two rows of eqs. 9-12 that one view (M, u, v) contributes.
void AddRows(const cv::Matx34d& M, double u, double v, int row, Eigen::Matrix<double, 4, 3>& A,
             Eigen::Vector4d& b) {
  for (int j = 0; j < 3; ++j) {
    A(row, j) = u * M(2, j) - M(0, j);
    A(row + 1, j) = v * M(2, j) - M(1, j);
  }
  b(row) = M(0, 3) - u * M(2, 3);
  b(row + 1) = M(1, 3) - v * M(2, 3);
}

double Reproj(const cv::Matx34d& M, const Eigen::Vector3d& X, double u, double v) {
  const double w = M(2, 0) * X.x() + M(2, 1) * X.y() + M(2, 2) * X.z() + M(2, 3);
  const double pu = (M(0, 0) * X.x() + M(0, 1) * X.y() + M(0, 2) * X.z() + M(0, 3)) / w;
  const double pv = (M(1, 0) * X.x() + M(1, 1) * X.y() + M(1, 2) * X.z() + M(1, 3)) / w;
  return std::hypot(pu - u, pv - v);
}
}  // namespace

Eigen::Vector3d TriangulateLinear(const cv::Matx34d& M1, const cv::Matx34d& M2, const cv::Point2d& x1,
                                  const cv::Point2d& x2) {
  Eigen::Matrix<double, 4, 3> A;
  Eigen::Vector4d b;
  AddRows(M1, x1.x, x1.y, 0, A, b);
  AddRows(M2, x2.x, x2.y, 2, A, b);
  // Least squares over the four equations (QR: better conditioned than normal equations).
  return A.colPivHouseholderQr().solve(b);
}

TriangulationResult TriangulateDisparity(const cv::Mat& disparity, const cv::Matx34d& P1, const cv::Matx34d& P2,
                                         const TriangulationOptions& o, const cv::Rect& area) {
  o.Check();
  STEPOVER_CHECK(disparity.empty() || disparity.type() == CV_32F);
  StageTimer timer;
  TriangulationResult out;
  double res = 0;
  const cv::Rect a = AreaIn(area, disparity.size());
  // The stride's grid is the whole map's: its first row and column in the area.
  auto first = [&](int from) { return (from + o.stride - 1) / o.stride * o.stride; };
  for (int y = first(a.y); y < a.br().y; y += o.stride) {
    const float* d = disparity.ptr<float>(y);
    for (int x = first(a.x); x < a.br().x; x += o.stride) {
      if (!std::isfinite(d[x]) || d[x] < o.min_disparity) continue;
      const cv::Point2d x1(x, y), x2(x - d[x], y);
      const Eigen::Vector3d X = TriangulateLinear(P1, P2, x1, x2);
      if (!X.allFinite()) continue;
      out.points.push_back(X);
      out.pixels.emplace_back(static_cast<float>(x), static_cast<float>(y));
      res += 0.5 * (Reproj(P1, X, x1.x, x1.y) + Reproj(P2, X, x2.x, x2.y));
    }
  }
  out.mean_residual_px = out.points.empty() ? 0.0 : res / out.points.size();
  out.ms = timer.ms();
  return out;
}

}  // namespace stepover::pipeline
