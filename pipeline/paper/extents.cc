#include "pipeline/paper/extents.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/geometry.h"
#include "core/stage_timer.h"
#include "core/stats.h"

namespace stepover::pipeline {

void ExtentsOptions::Check() const {
  STEPOVER_CHECK_GT(max_height_factor, 1);
  STEPOVER_CHECK_GE(outlier_margin, 0);
  STEPOVER_CHECK_GE(trim_fraction, 0);
  STEPOVER_CHECK_LT(trim_fraction, 0.25);
  STEPOVER_CHECK_GE(min_points, 3);
  STEPOVER_CHECK_GE(footprint_min_height_frac, 0);
  STEPOVER_CHECK_LT(footprint_min_height_frac, 1);
}

nlohmann::json ExtentsResult::Figures() const {
  return {{"LX", LX},         {"LY", LY},
          {"LZ", LZ},         {"ratio", {ratio[0], ratio[1], ratio[2]}},
          {"yaw_deg", yaw_deg}, {"points_in", points_in},
          {"points_used", points_used}, {"points_footprint", points_footprint}, {"scaled_by_height", scaled_by_height}};
}

ExtentsResult MeasureExtents(const std::vector<Eigen::Vector3d>& points, double height, const StereoCalib& calib,
                             const ExtentsOptions& o) {
  o.Check();
  StageTimer timer;
  ExtentsResult e;
  e.points_in = static_cast<int>(points.size());
  if (!calib.floor_plane) {
    e.reason = "extents: calib.yml has no floor_plane, so there is no floor-aligned frame for LX, LY, LZ";
    e.ms = timer.ms();
    return e;
  }
  const cv::Vec4d& fp = *calib.floor_plane;
  Plane plane;
  plane.n = Eigen::Vector3d(fp[0], fp[1], fp[2]).normalized();
  plane.d = fp[3];
  const FloorFrame frame = MakeFloorFrame(plane);

  // Floor frame, height filter.
  std::vector<Eigen::Vector3d> q;
  q.reserve(points.size());
  const double zmax = height > 0 ? o.max_height_factor * height : 1e9;
  for (const auto& p : points) {
    const Eigen::Vector3d f = frame.FromCamera(p);
    if (f.allFinite() && f.z() >= o.min_height && f.z() <= zmax) q.push_back(f);
  }
  // Stray matches along the line of sight: per floor axis, keep the points within the
  // central 96 % widened by `outlier_margin` of its width on each side.
  if (q.size() >= static_cast<size_t>(o.min_points)) {
    double lo[2], hi[2];
    for (int a = 0; a < 2; ++a) {
      std::vector<double> v;
      for (const auto& p : q) v.push_back(p[a]);
      const double q0 = QuantileNearestInPlace(&v, 0.02), q1 = QuantileNearestInPlace(&v, 0.98);
      lo[a] = q0 - o.outlier_margin * (q1 - q0);
      hi[a] = q1 + o.outlier_margin * (q1 - q0);
    }
    std::vector<Eigen::Vector3d> kept;
    for (const auto& p : q)
      if (p.x() >= lo[0] && p.x() <= hi[0] && p.y() >= lo[1] && p.y() <= hi[1]) kept.push_back(p);
    q.swap(kept);
  }
  e.points_used = static_cast<int>(q.size());
  if (e.points_used < o.min_points) {
    e.reason = "extents: only " + std::to_string(e.points_used) + " obstacle points after filtering (need " +
               std::to_string(o.min_points) + ")";
    e.ms = timer.ms();
    return e;
  }

  // The points that define the footprint (LX, LY); every point counts for LZ.
  std::vector<Eigen::Vector3d> top;
  const double zcut = height > 0 ? o.footprint_min_height_frac * height : -1e9;
  for (const auto& p : q)
    if (p.z() >= zcut) top.push_back(p);
  if (top.size() < static_cast<size_t>(o.min_points)) top = q;
  e.points_footprint = static_cast<int>(top.size());
  // Orientation of the footprint: the rectangle of least area over the points' XY,
  // with 1 % trimmed at each end of both sides (cv::minAreaRect's hull is at the mercy
  // of single stray points), searched in 0.5 deg steps over [0, 90).
  double theta = 0;
  if (o.align_to_footprint) {
    double best_area = 1e300;
    const size_t n = top.size();
    std::vector<double> u(n), v(n);
    // The four trimmed ends move little from one 0.5 deg step to the next (a projection
    // by at most 0.5 deg x the point's distance from the origin): each is the order
    // statistic of the few values beyond the last step's end widened by that much, exactly
    // (TrackedQuantile); the same values, in 1/4 of the time of four full selections.
    // The points are taken about their mean for the search (an area does not depend on
    // the origin, and the ends move by at most 0.5 deg x a point's distance from it).
    const double step = Deg2Rad(0.5);
    double mx = 0, my = 0;
    for (const auto& p : top) mx += p.x(), my += p.y();
    mx /= static_cast<double>(n), my /= static_cast<double>(n);
    std::vector<double> px(n), py(n);
    double reach = 0;
    for (size_t i = 0; i < n; ++i) {
      px[i] = top[i].x() - mx, py[i] = top[i].y() - my;
      reach = std::max(reach, std::hypot(px[i], py[i]));
    }
    const double margin = 1.05 * step * reach + 1e-12;
    TrackedQuantile ulo(n, 0.01, false, margin), uhi(n, 0.99, true, margin);
    TrackedQuantile vlo(n, 0.01, false, margin), vhi(n, 0.99, true, margin);
    for (int k = 0; k < 180; ++k) {
      const double th = Deg2Rad(0.5 * k), ct = std::cos(th), st = std::sin(th);
      // The four trackers take their candidates in the same pass.
      ulo.Start(), uhi.Start(), vlo.Start(), vhi.Start();
      for (size_t i = 0; i < n; ++i) {
        const double ui = ct * px[i] + st * py[i], vi = -st * px[i] + ct * py[i];
        u[i] = ui, v[i] = vi;
        ulo.Offer(ui), uhi.Offer(ui), vlo.Offer(vi), vhi.Offer(vi);
      }
      const double area = (uhi.Result(u) - ulo.Result(u)) * (vhi.Result(v) - vlo.Result(v));
      if (area < best_area) best_area = area, theta = th;
    }
  }
  const double c = std::cos(theta), s = std::sin(theta);
  std::vector<double> ax, ay, az;
  for (const auto& p : top) {
    ax.push_back(c * p.x() + s * p.y());
    ay.push_back(-s * p.x() + c * p.y());
  }
  for (const auto& p : q) az.push_back(p.z());
  const double t = o.trim_fraction;
  const double x0 = QuantileNearestInPlace(&ax, t), x1 = QuantileNearestInPlace(&ax, 1 - t);
  const double y0 = QuantileNearestInPlace(&ay, t), y1 = QuantileNearestInPlace(&ay, 1 - t);
  const double z0 = QuantileNearestInPlace(&az, t), z1 = QuantileNearestInPlace(&az, 1 - t);
  e.LX = x1 - x0;
  e.LY = y1 - y0;
  e.LZ = z1 - z0;
  if (!(e.LZ > 1e-6)) {
    e.reason = "extents: the obstacle's points have no vertical extent (LZ = 0)";
    e.ms = timer.ms();
    return e;
  }
  e.ratio = {e.LX / e.LZ, e.LY / e.LZ, 1.0};
  // The paper: real length and width = ratio * PH; otherwise the metric extents.
  const double scale = (o.scale_by_height && height > 0) ? height / e.LZ : 1.0;
  e.scaled_by_height = scale != 1.0;
  double sx = e.LX * scale, sy = e.LY * scale;
  e.height = height > 0 ? height : e.LZ;
  e.length = std::max(sx, sy);
  e.width = std::min(sx, sy);
  // Footprint: the rectangle (scaled about its centre to the reported size) on z = 0.
  const double cxa = 0.5 * (x0 + x1), cya = 0.5 * (y0 + y1);
  const double hx = 0.5 * sx, hy = 0.5 * sy;
  const double lx[4] = {-hx, hx, hx, -hx}, ly[4] = {-hy, -hy, hy, hy};
  double xmin = 1e300, xmax = -1e300;
  for (int k = 0; k < 4; ++k) {
    const double a = cxa + lx[k], b = cya + ly[k];
    e.footprint[k] = Eigen::Vector3d(c * a - s * b, s * a + c * b, 0.0);
    xmin = std::min(xmin, e.footprint[k].x());
    xmax = std::max(xmax, e.footprint[k].x());
  }
  e.distance = xmin;
  e.extent_along_walk = xmax - xmin;
  // The yaw of the length axis from the walking direction, in (-90, 90].
  double yaw = Rad2Deg(theta) + (sx >= sy ? 0.0 : 90.0);
  while (yaw > 90) yaw -= 180;
  while (yaw <= -90) yaw += 180;
  e.yaw_deg = yaw;
  e.ok = std::isfinite(e.length) && std::isfinite(e.width) && std::isfinite(e.height);
  if (!e.ok) e.reason = "extents: non-finite dimensions";
  e.ms = timer.ms();
  return e;
}

}  // namespace stepover::pipeline
