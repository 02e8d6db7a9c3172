#include "pipeline/robust/photo_refine.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace stepover::pipeline {

void PhotoRefineOptions::Check() const {
  STEPOVER_CHECK_GT(search_px, 0);
  STEPOVER_CHECK_GT(step_px, 0);
  STEPOVER_CHECK_GT(truncate, 0);
  STEPOVER_CHECK_GE(hidden_margin, 0);
  STEPOVER_CHECK_GT(max_pixels, 0);
  STEPOVER_CHECK_GE(passes, 0);
  STEPOVER_CHECK_GE(min_tstat, 0);
  STEPOVER_CHECK_GT(min_extent, 0);
}

nlohmann::json PhotoRefineResult::Figures() const {
  nlohmann::json mv = nlohmann::json::array();
  for (const Move& m : moves)
    mv.push_back({{"pass", m.pass}, {"face", m.face}, {"delta", m.delta}, {"tstat", m.tstat}, {"changed", m.changed}});
  return {{"ran", ran}, {"cost_before", cost_before}, {"cost_after", cost_after}, {"pixels", pixels},
          {"moves", mv}, {"max_tstat", max_tstat}, {"swapped", swapped}};
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

cv::Mat GreyFloat(const cv::Mat& img) {
  STEPOVER_CHECK(img.depth() == CV_8U);
  cv::Mat g, f;
  if (img.channels() == 1) g = img;
  else cv::cvtColor(img, g, img.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  g.convertTo(f, CV_32F);
  return f;
}

// Narrows [lo, hi] to the parameters t where o + t d lies in [a, c] along one axis (slab
// test); false when that leaves nothing.
bool Clip(double o, double d, double a, double c, double* lo, double* hi) {
  if (std::abs(d) < 1e-12) return o >= a && o <= c;
  double t0 = (a - o) / d, t1 = (c - o) / d;
  if (t0 > t1) std::swap(t0, t1);
  *lo = std::max(*lo, t0), *hi = std::min(*hi, t1);
  return *lo <= *hi;
}

// The box in its own frame: [-h0, h0] x [-h1, h1] x [0, h2].
struct LocalBox {
  double c = 1, s = 0, cx = 0, cy = 0, h[3] = {0, 0, 0};
  explicit LocalBox(const Box& b)
      : c(std::cos(Deg2Rad(b.yaw_deg))), s(std::sin(Deg2Rad(b.yaw_deg))), cx(b.cx), cy(b.cy),
        h{b.size_x / 2, b.size_y / 2, b.size_z} {}
  void Point(const Eigen::Vector3d& p, double out[3]) const {
    const double dx = p.x() - cx, dy = p.y() - cy;
    out[0] = c * dx + s * dy, out[1] = -s * dx + c * dy, out[2] = p.z();
  }
  void Direction(const Eigen::Vector3d& d, double out[3]) const {
    out[0] = c * d.x() + s * d.y(), out[1] = -s * d.x() + c * d.y(), out[2] = d.z();
  }
  // The ray parameter where o + t d enters the box, for t in (t_min, t_max); inf when it
  // does not (slab test).
  double Enter(const double o[3], const double d[3], double t_min, double t_max) const {
    double lo = t_min, hi = t_max;
    for (int k = 0; k < 3; ++k)
      if (!Clip(o[k], d[k], Low(k), h[k], &lo, &hi)) return kInf;
    return lo;
  }
  double Low(int k) const { return k == 2 ? 0.0 : -h[k]; }
};

// A left-image pixel: its ray (floor frame, scaled so that the parameter is the depth
// from the left camera), its floor point's depth, its grey level, and what it costs when
// the right camera cannot see it.
struct Ray {
  double u = 0;
  int v = 0;
  float left = 0;
  float hidden = 0;
  Eigen::Vector3d dir;
  double t_floor = kInf;
};

class PhotoCost {
 public:
  PhotoCost(const cv::Mat& right, const StereoCalib& calib, const FloorFrame& frame, double truncate)
      : right_(&right), truncate_(truncate), fb_(calib.f() * calib.baseline()), doffs_(calib.doffs()),
        cl_(frame.FromCamera(Eigen::Vector3d::Zero())),
        cr_(frame.FromCamera(Eigen::Vector3d(calib.baseline(), 0, 0))) {}

  PhotoCost(const cv::Mat& right, double truncate, double fb, double doffs, const Eigen::Vector3d& cl,
            const Eigen::Vector3d& cr)
      : right_(&right), truncate_(truncate), fb_(fb), doffs_(doffs), cl_(cl), cr_(cr) {}

  std::vector<Ray>& rays() { return rays_; }
  size_t size() const { return rays_.size(); }

  // The grey-level cost of matching ray r at disparity d (px).
  double MatchCost(const Ray& r, double d) const {
    const double xr = r.u - d;
    const int x0 = static_cast<int>(std::floor(xr));
    if (x0 < 0 || x0 + 1 >= right_->cols) return -1;
    const float* row = right_->ptr<float>(r.v);
    const double a = xr - x0;
    return std::min(truncate_, std::abs((1 - a) * row[x0] + a * row[x0 + 1] - r.left));
  }

  // Each ray's hidden cost: its best match at the integer disparities d_lo(ray) .. d_hi,
  // where d_lo is its floor's disparity less 4 px (0 without floor), plus the margin.
  void SetHiddenCosts(double d_hi, double margin) {
    for (Ray& r : rays_) {
      const double df = std::isfinite(r.t_floor) ? fb_ / r.t_floor - doffs_ : 0.0;
      double best = truncate_;
      for (int d = std::max(0, static_cast<int>(std::floor(df)) - 4); d <= static_cast<int>(std::ceil(d_hi)); ++d) {
        const double c = MatchCost(r, d);
        if (c >= 0) best = std::min(best, c);
      }
      r.hidden = static_cast<float>(std::min(truncate_, best + margin));
    }
  }

  // The rays whose cost can depend on where a face lies inside `slab` (the region it
  // sweeps), the rest of the box being `box`: their left ray up to its point (on `box` or
  // the floor), or the right camera's view of that point, crosses the slab. Every other
  // ray meets the same surface, seen or hidden alike, under every position.
  // The slab is grown by a micrometre: a ray that ends on a side face next to the moving
  // one touches the slab at its end alone, and rounding (the slab's centre is not the
  // box's) would decide whether it counts.
  PhotoCost Affected(const Box& slab, const Box& box) const {
    PhotoCost out(*right_, truncate_, fb_, doffs_, cl_, cr_);
    constexpr double kGrow = 1e-6;
    Box grown = slab;
    grown.size_x += 2 * kGrow, grown.size_y += 2 * kGrow, grown.size_z += kGrow;
    const LocalBox s(grown), b(box);
    double sl[3], sr[3], bl[3];
    s.Point(cl_, sl);
    s.Point(cr_, sr);
    b.Point(cl_, bl);
    for (const Ray& r : rays_) {
      double ds[3], db[3];
      s.Direction(r.dir, ds);
      b.Direction(r.dir, db);
      const double t = std::min(b.Enter(bl, db, 1e-6, r.t_floor), r.t_floor);
      bool hit = std::isfinite(s.Enter(sl, ds, 1e-6, std::min(t, 1e3)));
      if (!hit && std::isfinite(t)) {
        const double q[3] = {sl[0] + t * ds[0] - sr[0], sl[1] + t * ds[1] - sr[1], sl[2] + t * ds[2] - sr[2]};
        hit = std::isfinite(s.Enter(sr, q, 1e-6, 1 - 1e-6));
      }
      if (hit) out.rays_.push_back(r);
    }
    return out;
  }

  // Sum() of best with one face moved by each of `deltas` (MoveFace), at once: every box
  // is taken in best's own frame, where they differ in one bound, and what does not depend
  // on the face (each ray's direction, its slab interval on the other axes, its floor
  // point's) is computed once per ray.
  std::vector<double> FaceSums(const Box& best, int face, const std::vector<double>& deltas) const {
    std::vector<double> sums(deltas.size(), 0.0);
    const LocalBox b(best);
    const int axis = face < 2 ? 0 : 1;
    const bool upper = face % 2 == 0;
    double ol[3], orr[3];
    b.Point(cl_, ol);
    b.Point(cr_, orr);
    // The interval of t where o + t d lies inside the bounds of every axis but `axis`.
    // (Empty: first > second.)
    auto fixed = [&](const double o[3], const double d[3], double lo, double hi) {
      for (int k = 0; k < 3; ++k)
        if (k != axis && !Clip(o[k], d[k], b.Low(k), b.h[k], &lo, &hi)) return std::pair<double, double>(1, 0);
      return std::pair<double, double>(lo, hi);
    };
    // Entry into the moved box given the other axes' interval; inf when none.
    auto enter = [&](const double o[3], const double d[3], std::pair<double, double> iv, double delta) {
      if (iv.first > iv.second) return kInf;
      const double a = upper ? b.Low(axis) : b.Low(axis) - delta, c = upper ? b.h[axis] + delta : b.h[axis];
      return Clip(o[axis], d[axis], a, c, &iv.first, &iv.second) ? iv.first : kInf;
    };
    for (const Ray& r : rays_) {
      double dl[3];
      b.Direction(r.dir, dl);
      const auto left = fixed(ol, dl, 1e-6, r.t_floor);
      double qf[3] = {0, 0, 0}, floor_cost = -1;
      std::pair<double, double> right_floor(1, 0);
      if (std::isfinite(r.t_floor)) {
        for (int k = 0; k < 3; ++k) qf[k] = ol[k] + r.t_floor * dl[k] - orr[k];
        right_floor = fixed(orr, qf, 1e-6, 1 - 1e-6);
        floor_cost = MatchCost(r, fb_ / r.t_floor - doffs_);
      }
      for (size_t j = 0; j < deltas.size(); ++j) {
        const double tb = enter(ol, dl, left, deltas[j]);
        double c = r.hidden;
        if (std::isfinite(tb)) {
          const double q[3] = {ol[0] + tb * dl[0] - orr[0], ol[1] + tb * dl[1] - orr[1], ol[2] + tb * dl[2] - orr[2]};
          if (!std::isfinite(enter(orr, q, fixed(orr, q, 1e-6, 1 - 1e-6), deltas[j]))) {
            const double m = MatchCost(r, fb_ / tb - doffs_);
            if (m >= 0) c = m;
          }
        } else if (std::isfinite(r.t_floor)) {
          if (!std::isfinite(enter(orr, qf, right_floor, deltas[j])) && floor_cost >= 0) c = floor_cost;
        }
        sums[j] += c;
      }
    }
    return sums;
  }

  // The sum of the rays' costs under `box`; each ray's cost in `per_ray` when given.
  double Sum(const Box& box, std::vector<float>* per_ray = nullptr) const {
    if (per_ray) per_ray->resize(rays_.size());
    const LocalBox b(box);
    double ol[3], orr[3];
    b.Point(cl_, ol);
    b.Point(cr_, orr);
    double sum = 0;
    for (size_t i = 0; i < rays_.size(); ++i) {
      const Ray& r = rays_[i];
      double dl[3];
      b.Direction(r.dir, dl);
      const double t = std::min(b.Enter(ol, dl, 1e-6, r.t_floor), r.t_floor);
      double c = r.hidden;
      if (std::isfinite(t)) {
        // Seen by the right camera unless its ray there enters the box first (floor
        // behind the box, or a face the right camera sees from behind).
        const double q[3] = {ol[0] + t * dl[0] - orr[0], ol[1] + t * dl[1] - orr[1], ol[2] + t * dl[2] - orr[2]};
        if (!std::isfinite(b.Enter(orr, q, 1e-6, 1 - 1e-6))) {
          const double m = MatchCost(r, fb_ / t - doffs_);
          if (m >= 0) c = m;
        }
      }
      sum += c;
      if (per_ray) (*per_ray)[i] = static_cast<float>(c);
    }
    return sum;
  }

 private:
  const cv::Mat* right_;
  double truncate_, fb_, doffs_;
  Eigen::Vector3d cl_, cr_;
  std::vector<Ray> rays_;
};

// The box with one side face moved outward by `delta` (m): face 0 +x, 1 -x, 2 +y, 3 -y.
Box MoveFace(const Box& b, int face, double delta) {
  Box o = b;
  const double c = std::cos(Deg2Rad(b.yaw_deg)), s = std::sin(Deg2Rad(b.yaw_deg));
  const double sign = face % 2 == 0 ? 1.0 : -1.0;
  if (face < 2) {
    o.size_x += delta;
    o.cx += sign * c * delta / 2, o.cy += sign * s * delta / 2;
  } else {
    o.size_y += delta;
    o.cx -= sign * s * delta / 2, o.cy += sign * c * delta / 2;
  }
  return o;
}

// The paired t statistic of a - b over the pixels where they differ, and their number.
std::pair<double, int> PairedT(const std::vector<float>& a, const std::vector<float>& b) {
  double s = 0, ss = 0;
  int n = 0;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i] != b[i]) {
      const double d = a[i] - b[i];
      s += d, ss += d * d, ++n;
    }
  if (n < 2) return {0.0, n};
  const double mean = s / n, var = (ss - n * mean * mean) / (n - 1);
  return {var > 0 ? mean / std::sqrt(var / n) : 0.0, n};
}

}  // namespace

PhotoRefineResult RefineBoxPhotometric(const cv::Mat& left, const cv::Mat& right, const StereoCalib& calib,
                                       const FloorFrame& frame, const Box& box, double depth,
                                       const PhotoRefineOptions& o) {
  o.Check();
  PhotoRefineResult res;
  res.box = box;
  STEPOVER_CHECK(left.size() == right.size());
  if (!(depth > 0) || !(box.size_x > 0) || !(box.size_y > 0) || !(box.size_z > 0)) return res;
  const double range = o.search_px * depth / calib.f(), step = o.step_px * depth / calib.f();

  // The pixels: the bounding rectangle of the box grown by the search range, projected;
  // the largest disparity there bounds the hidden pixels' search.
  Box grown = box;
  grown.size_x += 2 * range, grown.size_y += 2 * range, grown.size_z += range;
  const double fy = calib.P1(1, 1), fb = calib.f() * calib.baseline();
  double u0 = kInf, u1 = -kInf, v0 = kInf, v1 = -kInf, d_hi = 0;
  for (const Eigen::Vector3d& corner : grown.Corners()) {
    const Eigen::Vector3d p = frame.ToCamera(corner);
    if (p.z() <= 1e-3) return res;  // behind the camera: not a box this refines
    const double u = calib.f() * p.x() / p.z() + calib.cx(), v = fy * p.y() / p.z() + calib.cy();
    u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
    d_hi = std::max(d_hi, fb / p.z() - calib.doffs() + 2);
  }
  d_hi = std::min(d_hi, static_cast<double>(left.cols));  // no match lies further
  const cv::Rect rect = cv::Rect(cv::Point(static_cast<int>(std::floor(u0)), static_cast<int>(std::floor(v0))),
                                 cv::Point(static_cast<int>(std::ceil(u1)) + 1, static_cast<int>(std::ceil(v1)) + 1)) &
                        cv::Rect(0, 0, left.cols, left.rows);
  if (rect.area() <= 0) return res;

  const cv::Mat gl = GreyFloat(left), gr = GreyFloat(right);
  PhotoCost cost(gr, calib, frame, o.truncate);
  const size_t stride = (static_cast<size_t>(rect.area()) + o.max_pixels - 1) / o.max_pixels;
  const Eigen::Vector3d cl = frame.FromCamera(Eigen::Vector3d::Zero());
  for (size_t i = 0; i < static_cast<size_t>(rect.area()); i += stride) {
    const int x = rect.x + static_cast<int>(i % rect.width), y = rect.y + static_cast<int>(i / rect.width);
    Ray r;
    r.u = x, r.v = y;
    r.left = gl.at<float>(y, x);
    r.dir = frame.R * Eigen::Vector3d((x - calib.cx()) / calib.f(), (y - calib.cy()) / fy, 1.0);
    if (r.dir.z() < -1e-9) r.t_floor = -cl.z() / r.dir.z();
    cost.rays().push_back(r);
  }
  cost.SetHiddenCosts(d_hi, o.hidden_margin);
  res.pixels = static_cast<int>(cost.size());
  res.ran = true;

  Box best = box;
  res.cost_before = cost.Sum(best) / cost.size();
  const int n = static_cast<int>(std::floor(o.search_px / o.step_px + 1e-9));
  std::vector<float> c0, c1;
  for (int pass = 0; pass < o.passes; ++pass) {
    bool moved = false;
    for (int face = 0; face < 4; ++face) {
      // Only the pixels whose rays meet the slab the face sweeps can change.
      const double extent = face < 2 ? best.size_x : best.size_y;
      // The innermost position searched (none inside a box already under min_extent).
      const double inner = std::min(0.0, std::max(-n * step, o.min_extent - extent));
      Box slab = MoveFace(best, face, n * step);
      const double reach = n * step - inner;  // the slab's thickness
      slab = MoveFace(slab, face ^ 1, -(extent + n * step - reach));  // its other side to the innermost position
      const PhotoCost sub = cost.Affected(slab, best);
      std::vector<double> deltas = {0.0};
      for (int k = -n; k <= n; ++k)
        if (k != 0 && extent + k * step >= o.min_extent) deltas.push_back(k * step);
      const std::vector<double> sums = sub.FaceSums(best, face, deltas);
      double face_best = sums[0], face_delta = 0;
      for (size_t j = 1; j < deltas.size(); ++j)
        if (sums[j] < face_best) face_best = sums[j], face_delta = deltas[j];
      if (face_delta == 0) continue;
      sub.Sum(best, &c0);
      sub.Sum(MoveFace(best, face, face_delta), &c1);
      const auto [t, changed] = PairedT(c0, c1);
      res.max_tstat[face] = std::max(res.max_tstat[face], t);
      if (t < o.min_tstat) continue;
      best = MoveFace(best, face, face_delta);
      res.moves.push_back({pass, face, face_delta, t, changed});
      moved = true;
    }
    if (!moved) break;
  }
  res.cost_after = cost.Sum(best) / cost.size();
  if (best.size_x < best.size_y) {
    res.swapped = true;
    std::swap(best.size_x, best.size_y);
    best.yaw_deg += best.yaw_deg < 0 ? 90 : -90;
  }
  res.box = best;
  return res;
}

}  // namespace stepover::pipeline
