#include "pipeline/robust/box_result.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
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

namespace {
// Narrows [*t0, *t1] to the t at which lo <= a + t d <= hi; false when none is left.
bool ClipToSlab(double a, double d, double lo, double hi, double* t0, double* t1) {
  if (std::abs(d) < 1e-15) return a >= lo && a <= hi;
  double ta = (lo - a) / d, tb = (hi - a) / d;
  if (ta > tb) std::swap(ta, tb);
  *t0 = std::max(*t0, ta), *t1 = std::min(*t1, tb);
  return *t0 <= *t1;
}

// A fitted box's footprint on the floor: its centre and its two axes (along size_x and
// size_y).
struct Footprint {
  Eigen::Vector2d centre, ax, ay;
  explicit Footprint(const Box& box) {
    const auto c = box.Corners();
    centre = 0.25 * (c[0] + c[1] + c[2] + c[3]).head<2>();
    ax = (c[1] - c[0]).head<2>().normalized(), ay = (c[3] - c[0]).head<2>().normalized();
  }
};

// The smallest growth g >= 0 of the face u = hl (of the rectangle |u| <= hl, |v| <= hw)
// at which the 2-D segment a -> b meets the grown rectangle; +inf when it never does, -1
// when it already meets the rectangle itself.
double GrowthToMeet(double au, double av, double bu, double bv, double hl, double hw) {
  double t0 = 0, t1 = 1;
  if (!ClipToSlab(av, bv - av, -hw, hw, &t0, &t1) || !ClipToSlab(au, bu - au, -hl, 1e300, &t0, &t1))
    return std::numeric_limits<double>::infinity();
  const double umin = std::min(au + t0 * (bu - au), au + t1 * (bu - au));
  return umin < hl ? -1 : umin - hl;
}
}  // namespace

void FreeSpaceOptions::Check() const {
  STEPOVER_CHECK_GE(stop, 0.0);
  STEPOVER_CHECK_GT(band, 0.0);
  STEPOVER_CHECK_GE(min_pixels, 1);
  STEPOVER_CHECK_GT(min_free, 0.0);
  STEPOVER_CHECK_LE(min_free, 1.0);
  STEPOVER_CHECK_GT(max_room, 0.0);
  STEPOVER_CHECK_GE(far_room, 0.0);
  STEPOVER_CHECK_LT(far_room, max_room);
  STEPOVER_CHECK_GE(min_seen, 0.0);
  STEPOVER_CHECK_GE(min_far_pixels, 0);
  STEPOVER_CHECK_GE(unseen_room, 0.0);
}

FreeSpaceRoom FreeSpaceAround(const Box& box, const cv::Mat& label, const FloorFrame& frame, double fx, double fy,
                              double cx, double cy, double baseline, const FreeSpaceOptions& o) {
  const Footprint fp(box);
  const Eigen::Vector2d &centre = fp.centre, &ax = fp.ax, &ay = fp.ay;
  const double hx = box.size_x / 2, hy = box.size_y / 2, h = box.size_z;
  const Eigen::Vector3d camera = frame.FromCamera(Eigen::Vector3d::Zero());
  const Eigen::Vector3d right = frame.FromCamera(Eigen::Vector3d(baseline, 0, 0));
  // The growth of each face at which the box meets the part of the ray from `from` to
  // `end` below its top (the four faces' order of FreeSpaceRoom).
  auto growths = [&](const Eigen::Vector3d& from, const Eigen::Vector3d& end, double* g) {
    const Eigen::Vector3d d = end - from;
    const Eigen::Vector3d start = from + d * std::max(0.0, (h - from.z()) / d.z());
    const Eigen::Vector2d a = start.head<2>() - centre, b = end.head<2>() - centre;
    const double au = a.dot(ax), av = a.dot(ay), bu = b.dot(ax), bv = b.dot(ay);
    g[0] = GrowthToMeet(au, av, bu, bv, hx, hy), g[1] = GrowthToMeet(-au, av, -bu, bv, hx, hy);
    g[2] = GrowthToMeet(av, au, bv, bu, hy, hx), g[3] = GrowthToMeet(-av, au, -bv, bu, hy, hx);
    // The top: the ray's height where it leaves the footprint (it descends, so that is
    // its lowest point over the box).
    const Eigen::Vector2d f0 = from.head<2>() - centre;
    const double fu = f0.dot(ax), fv = f0.dot(ay);
    double t0 = 0, t1 = 1;
    if (!ClipToSlab(fu, bu - fu, -hx, hx, &t0, &t1) || !ClipToSlab(fv, bv - fv, -hy, hy, &t0, &t1)) {
      g[4] = std::numeric_limits<double>::infinity();
    } else {
      const double z_out = from.z() + t1 * d.z();
      g[4] = z_out <= h ? -1.0 : z_out - h;
    }
  };
  const int bins = static_cast<int>(std::ceil(o.max_room / o.band));
  std::array<std::vector<int>, kFreeSpaceFaces> total, free;
  for (int k = 0; k < kFreeSpaceFaces; ++k) total[k].assign(bins, 0), free[k].assign(bins, 0);
  // The pixels near the box: the image rectangle around the box grown by max_room.
  Box grown = box;
  grown.size_x += 2 * o.max_room, grown.size_y += 2 * o.max_room;
  double u0 = label.cols, u1 = 0, v0 = label.rows, v1 = 0;
  for (const Eigen::Vector3d& q : grown.Corners()) {
    const Eigen::Vector3d x = frame.ToCamera(q);
    if (!(x.z() > 1e-3)) {
      u0 = 0, u1 = label.cols, v0 = 0, v1 = label.rows;
      break;
    }
    u0 = std::min(u0, fx * x.x() / x.z() + cx), u1 = std::max(u1, fx * x.x() / x.z() + cx);
    v0 = std::min(v0, fy * x.y() / x.z() + cy), v1 = std::max(v1, fy * x.y() / x.z() + cy);
  }
  const int ua = std::max(0, static_cast<int>(u0)), ub = std::min(label.cols, static_cast<int>(u1) + 1);
  const int va = std::max(0, static_cast<int>(v0)), vb = std::min(label.rows, static_cast<int>(v1) + 1);
  int far_all = 0, far_all_free = 0;  // pixels at least far_room from every face
  if (camera.z() > h && right.z() > h)
    for (int v = va; v < vb; ++v)
      for (int u = ua; u < ub; ++u) {
        const Eigen::Vector3d dir = frame.R * Eigen::Vector3d((u - cx) / fx, (v - cy) / fy, 1.0);
        if (!(dir.z() < -1e-9)) continue;
        const double t_floor = -camera.z() / dir.z(), len = t_floor * dir.norm();
        if (!(len > o.stop)) continue;
        const Eigen::Vector3d end = camera + dir * (t_floor * (len - o.stop) / len);
        // A pixel's floor shows disparity only while the right camera sees it too: it
        // tells about the growths below both views' (none where the fitted box already
        // hides it from the right camera: SGBM's occlusion beside the box).
        double g[kFreeSpaceFaces], gr[kFreeSpaceFaces];
        growths(camera, end, g);
        growths(right, end, gr);
        for (int k = 0; k < kFreeSpaceFaces; ++k) g[k] = gr[k] < 0 ? -1.0 : std::min(g[k], gr[k]);
        const bool floor_seen = label.at<uchar>(v, u) == 1;
        double nearest = std::numeric_limits<double>::infinity();
        bool any = false;
        for (double x : g)
          if (x >= 0) nearest = std::min(nearest, x), any = true;
        if (any && nearest >= o.far_room && nearest < o.max_room) ++far_all, far_all_free += floor_seen;
        for (int k = 0; k < kFreeSpaceFaces; ++k) {
          if (!(g[k] >= 0) || !(g[k] < o.max_room)) continue;
          const int bin = static_cast<int>(g[k] / o.band);
          if (bin >= bins) continue;
          ++total[k][bin];
          free[k][bin] += floor_seen;
        }
      }
  FreeSpaceRoom r;
  for (int k = 0; k < kFreeSpaceFaces; ++k) {
    // How much of the floor this face looks onto shows disparity where nothing stands:
    // the bands from far_room on.
    int far_total = 0, far_free = 0;
    for (int bin = static_cast<int>(o.far_room / o.band); bin < bins; ++bin)
      far_total += total[k][bin], far_free += free[k][bin];
    // Too little of it in the image: the floor at that distance from every face.
    if (far_total < o.min_far_pixels) far_total = far_all, far_free = far_all_free;
    r.seen[k] = far_total > 0 ? double(far_free) / far_total : 0.0;
    if (far_total < o.min_pixels || r.seen[k] < o.min_seen) {  // the floor tells nothing
      r.room[k] = o.unseen_room;
      continue;
    }
    r.room[k] = o.max_room;
    for (int bin = 0; bin < bins; ++bin)
      if (total[k][bin] >= o.min_pixels && free[k][bin] >= o.min_free * r.seen[k] * total[k][bin]) {
        r.room[k] = bin * o.band;
        break;
      }
  }
  return r;
}

nlohmann::json BoundSigmasByFreeSpace(const FreeSpaceRoom& room, bool x_is_length, double sigmas, bool height,
                                      double collapsed_extent, const FreeSpaceOptions& options, Obstacle* ob,
                                      bool collapsed_anyway) {
  STEPOVER_CHECK(sigmas > 0 && ob->sigma_length && ob->sigma_width);
  const double room_l = x_is_length ? room.along_x() : room.along_y();
  const double room_w = x_is_length ? room.along_y() : room.along_x();
  nlohmann::json fig = {{"room", room.room}, {"seen", room.seen},
                        {"sigma_before", {*ob->sigma_length, *ob->sigma_width}}};
  ob->sigma_length = std::max(*ob->sigma_length, room_l / sigmas);
  ob->sigma_width = std::max(*ob->sigma_width, room_w / sigmas);
  const double ms = options.min_seen;
  const bool bounded_l = x_is_length ? room.bounds_x(ms) : room.bounds_y(ms);
  const bool bounded_w = x_is_length ? room.bounds_y(ms) : room.bounds_x(ms);
  const bool collapsed_l = ob->length < collapsed_extent && !bounded_l;
  const bool collapsed_w = ob->width < collapsed_extent && !bounded_w;
  const double unknown = options.max_room / sigmas;
  // A collapsed fit did not find the box (it took an edge, a face's fragment): the other
  // extent is no better known, unless its own faces' floor bounds it.
  const bool collapsed = collapsed_l || collapsed_w || collapsed_anyway;
  if (collapsed && !bounded_l) ob->sigma_length = std::max(*ob->sigma_length, unknown);
  if (collapsed && !bounded_w) ob->sigma_width = std::max(*ob->sigma_width, unknown);
  fig["collapsed"] = {collapsed_l, collapsed_w};
  if (collapsed_anyway) fig["collapsed_unverified"] = true;
  if (height && ob->sigma_height) {
    fig["sigma_height_before"] = *ob->sigma_height;
    ob->sigma_height = std::max(*ob->sigma_height, room.above() / sigmas);
  }
  return fig;
}

nlohmann::json WidenUnseenExtents(const FreeSpaceRoom& room, bool x_is_length, double max_seen, double sigma,
                                  Obstacle* ob) {
  STEPOVER_CHECK(ob->sigma_length && ob->sigma_width && sigma >= 0);
  const bool unseen_x = room.seen[0] < max_seen && room.seen[1] < max_seen;
  const bool unseen_y = room.seen[2] < max_seen && room.seen[3] < max_seen;
  const bool unseen_l = x_is_length ? unseen_x : unseen_y;
  const bool unseen_w = x_is_length ? unseen_y : unseen_x;
  if (unseen_l) ob->sigma_length = std::hypot(*ob->sigma_length, sigma);
  if (unseen_w) ob->sigma_width = std::hypot(*ob->sigma_width, sigma);
  return {{"unseen", {unseen_l, unseen_w}}, {"sigma", sigma}};
}

FloorUnderBox CountFloorUnderBox(const Box& box, const std::vector<Eigen::Vector3d>& points, double margin,
                                 double floor_tol) {
  const Footprint fp(box);
  const double hx = box.size_x / 2 - margin, hy = box.size_y / 2 - margin;
  FloorUnderBox r;
  if (!(hx > 0 && hy > 0)) return r;
  for (const Eigen::Vector3d& q : points) {
    const Eigen::Vector2d a = q.head<2>() - fp.centre;
    if (std::abs(a.dot(fp.ax)) >= hx || std::abs(a.dot(fp.ay)) >= hy) continue;
    ++r.inside;
    r.floor += std::abs(q.z()) <= floor_tol;
  }
  return r;
}

bool FloorUnderBoxTooLarge(const FloorUnderBox& under, int min_points, double min_fraction) {
  return under.floor >= min_points && under.floor >= min_fraction * under.inside;
}

nlohmann::json BoundSigmasByFloorUnderBox(const FloorUnderBox& under, int min_points, double min_fraction,
                                          Obstacle* ob) {
  STEPOVER_CHECK(ob->sigma_length && ob->sigma_width);
  const bool applies = FloorUnderBoxTooLarge(under, min_points, min_fraction);
  nlohmann::json fig = {{"inside", under.inside}, {"floor", under.floor}, {"too_large", applies},
                        {"sigma_before", {*ob->sigma_length, *ob->sigma_width}}};
  if (applies) {
    ob->sigma_length = std::max(*ob->sigma_length, ob->length / 2);
    ob->sigma_width = std::max(*ob->sigma_width, ob->width / 2);
  }
  return fig;
}

StageReport DecideOnUpperBound(const RobotSpec& robot, double sigmas, double height_sigmas, Obstacle* ob) {
  StageTimer t;
  const double margin_h = height_sigmas * ob->sigma_height.value_or(0.0);
  const double margin_x = sigmas * std::max(ob->sigma_length.value_or(0.0), ob->sigma_width.value_or(0.0));
  ob->decision = Decide(robot, ob->height + margin_h, ob->extent_along_walk + margin_x);
  return {"decision", t.ms(),
          {{"crossable", ob->decision.crossable}, {"step_height", ob->decision.step_height},
           {"step_length", ob->decision.step_length}, {"height_margin", margin_h},
           {"extent_margin", margin_x}}};
}

}  // namespace stepover::pipeline
