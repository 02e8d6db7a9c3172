#include "pipeline/robust/box_result.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/stage_timer.h"

namespace stepover::pipeline {

bool AllFinite(std::initializer_list<double> values) {
  for (double x : values)
    if (!std::isfinite(x)) return false;
  return true;
}

std::vector<Eigen::Vector2d> SamplePolygon(const std::vector<cv::Point2f>& poly, double step) {
  std::vector<Eigen::Vector2d> out;
  for (size_t i = 0; i < poly.size(); ++i) {
    const cv::Point2f a = poly[i], b = poly[(i + 1) % poly.size()];
    const double len = std::hypot(b.x - a.x, b.y - a.y);
    const int n = std::max(1, static_cast<int>(len / step));
    for (int k = 0; k < n; ++k) {
      const double f = static_cast<double>(k) / n;
      out.emplace_back(a.x + f * (b.x - a.x), a.y + f * (b.y - a.y));
    }
  }
  return out;
}

BoxView ViewOf(const FloorFrame& frame, const StereoCalib& calib, bool right, int width, int height) {
  BoxView v;
  v.Rt = frame.R.transpose();
  v.origin = frame.origin;
  Eigen::Vector3d centre_cam = Eigen::Vector3d::Zero();
  if (right) {
    v.origin.x() -= calib.baseline();
    centre_cam.x() = calib.baseline();
  }
  v.center = frame.FromCamera(centre_cam);
  v.fx = calib.f();
  v.fy = calib.P1(1, 1);
  v.cx = right ? calib.cx_right() : calib.cx();
  v.cy = calib.cy();
  v.width = width;
  v.height = height;
  return v;
}

std::vector<Eigen::Vector2d> RightHullOutline(const cv::Mat& region, const cv::Mat& disparity) {
  std::vector<cv::Point2f> pts, hull;
  for (int v = 0; v < disparity.rows; ++v) {
    const uchar* rp = region.ptr<uchar>(v);
    const float* dp = disparity.ptr<float>(v);
    for (int u = 0; u < disparity.cols; ++u)
      if (rp[u] && std::isfinite(dp[u])) pts.emplace_back(static_cast<float>(u - dp[u]), static_cast<float>(v));
  }
  if (pts.size() < 3) return {};
  cv::convexHull(pts, hull);
  return SamplePolygon(hull, 2.0);
}

cv::Mat BoxMask(const Box& box, const FloorFrame& frame, const StereoCalib& calib, cv::Size size) {
  std::vector<cv::Point> px;
  for (const auto& c : box.Corners()) {
    const Eigen::Vector3d x = frame.ToCamera(c);
    if (x.z() <= 1e-6) return cv::Mat();
    px.emplace_back(cvRound(calib.f() * x.x() / x.z() + calib.cx()),
                    cvRound(calib.P1(1, 1) * x.y() / x.z() + calib.cy()));
  }
  std::vector<cv::Point> hull;
  cv::convexHull(px, hull);
  cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
  cv::fillConvexPoly(mask, hull, cv::Scalar(255));
  return mask;
}

Obstacle ObstacleFromBox(const BoxFitResult& fit) {
  const Box& b = fit.box;
  Obstacle ob;
  ob.length = b.length();
  ob.width = b.width();
  ob.height = b.height();
  const auto corners = b.Corners();
  double xmin = 1e300, xmax = -1e300;
  for (int k = 0; k < 4; ++k) {
    ob.footprint_floor[k] = corners[k];
    xmin = std::min(xmin, corners[k].x());
    xmax = std::max(xmax, corners[k].x());
  }
  ob.distance = xmin;
  ob.extent_along_walk = xmax - xmin;
  if (fit.covariance_ok && AllFinite({fit.sigma_length, fit.sigma_width, fit.sigma_height})) {
    ob.sigma_length = fit.sigma_length;
    ob.sigma_width = fit.sigma_width;
    ob.sigma_height = fit.sigma_height;
  }
  return ob;
}

StageReport DecideOnUpperBound(const RobotSpec& robot, double k, Obstacle* ob) {
  StageTimer t;
  const double margin_h = k * ob->sigma_height.value_or(0.0);
  const double margin_x = k * std::max(ob->sigma_length.value_or(0.0), ob->sigma_width.value_or(0.0));
  ob->decision = Decide(robot, ob->height + margin_h, ob->extent_along_walk + margin_x);
  return {"decision", t.ms(),
          {{"crossable", ob->decision.crossable}, {"step_height", ob->decision.step_height},
           {"step_length", ob->decision.step_length}, {"height_margin", margin_h},
           {"extent_margin", margin_x}}};
}

}  // namespace stepover::pipeline
