#include "pipeline/robust/box_fit.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <type_traits>

#include <ceres/ceres.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/stage_timer.h"
#include "core/stats.h"

namespace stepover::pipeline {

void BoxFitOptions::Check() const {
  for (double r : edge_search_px) STEPOVER_CHECK_GT(r, 0.0);
  STEPOVER_CHECK_GT(edge_loss_sigmas, 0.0);
  STEPOVER_CHECK_GT(silhouette_sigma_px, 0.0);
  STEPOVER_CHECK_GE(silhouette_weight_with_edges, 0.0);
  STEPOVER_CHECK_GE(min_edge_targets, 0);
  STEPOVER_CHECK_GT(height_percentile, 0.5);
  STEPOVER_CHECK_LE(height_percentile, 1.0);
  STEPOVER_CHECK_MSG(loss == "cauchy" || loss == "huber" || loss == "none", "loss = \"" + loss + "\"");
  STEPOVER_CHECK_GT(loss_scale, 0);
  STEPOVER_CHECK_GE(free_space_margin, 0);
  STEPOVER_CHECK_GE(free_space_stop, 0);
  STEPOVER_CHECK_GE(free_space_weight, 0);
  STEPOVER_CHECK_GE(max_points, 10);
  STEPOVER_CHECK_GE(max_rays, 0);
  STEPOVER_CHECK_GT(max_iterations, 0);
  STEPOVER_CHECK_GE(correlated_points, 1);
  STEPOVER_CHECK_GE(edge_sigma_px, 0);
  STEPOVER_CHECK_GT(max_edge_sigma, 0);
  STEPOVER_CHECK_GE(disparity_bias_px, 0);
  STEPOVER_CHECK_GE(restart_silhouette_px, 0);
  STEPOVER_CHECK_GT(restart_gain, 0);
  STEPOVER_CHECK_LE(restart_gain, 1);
  STEPOVER_CHECK_GE(diagonal_start_deg, 0);
  STEPOVER_CHECK_LT(diagonal_start_deg, 90);
  STEPOVER_CHECK_GT(diagonal_gain, 0);
  STEPOVER_CHECK_LE(diagonal_gain, 1);
  STEPOVER_CHECK_GE(diagonal_abandon_after, 0);
  STEPOVER_CHECK_GE(diagonal_abandon_ratio, 1);
  STEPOVER_CHECK_GE(max_seen_floor_points, 0);
  STEPOVER_CHECK_GE(seen_floor_weight, 0);
}

nlohmann::json BoxFitResult::Figures() const {
  auto box_json = [](const Box& b) {
    return nlohmann::json{{"cx", b.cx}, {"cy", b.cy}, {"yaw_deg", b.yaw_deg},
                          {"size", {b.size_x, b.size_y, b.size_z}}};
  };
  nlohmann::json j = {{"ok", ok}, {"points", points}, {"rays", rays}, {"silhouette_points", silhouette_points},
                      {"silhouette_rms_px", silhouette_rms_px}, {"silhouette_scale_px", silhouette_scale_px},
                      {"visible_faces", visible_faces},
                      {"restarts", restarts}, {"restarted", restarted}, {"restarts_on_floor", restarts_on_floor},
                      {"diagonal", diagonal}, {"diagonal_abandoned", diagonal_abandoned},
                      {"floor_refit", floor_refit}, {"floor_refit_under", floor_refit_under},
                      {"floor_refit_shift", floor_refit_shift},
                      {"iterations", iterations}, {"initial_cost", initial_cost}, {"final_cost", final_cost},
                      {"residual_scale", residual_scale}, {"mean_depth", mean_depth},
                      {"edge_targets", edge_targets}, {"edge_rounds", edge_rounds}, {"edge_rms_px", edge_rms_px},
                      {"sigma_height_floor", sigma_height_floor}, {"sigma_scale_rel", sigma_scale_rel},
                      {"sigma_outline", sigma_outline},
                      {"covariance_ok", covariance_ok}, {"initial", box_json(initial)}, {"fitted", box_json(box)},
                      {"sigma_cov", {sigma_length_cov, sigma_width_cov, sigma_height_cov}},
                      {"sigma", {sigma_length, sigma_width, sigma_height}}};
  nlohmann::json solved = nlohmann::json::array();
  for (const SolveRecord& a : solves)
    solved.push_back({{"name", a.name}, {"finite", a.finite}, {"abandoned", a.abandoned}, {"final_cost", a.final_cost},
                      {"silhouette_rms_px", a.silhouette_rms_px}, {"box", box_json(a.box)}});
  j["solves"] = solved;
  if (!reason.empty()) j["reason"] = reason;
  return j;
}

namespace {

// Face bits: +x, -x, +y, -y (box frame), top.
enum : int { kPosX = 1, kNegX = 2, kPosY = 4, kNegY = 8, kTop = 16 };

template <typename T>
T Excess(const T& v, const T& half) {  // how far |v| lies outside [-half, half]
  const T a = v < T(0) ? -v : v;
  return a > half ? a - half : T(0);
}

// The bits of a parameter (a double, or a Jet's value and derivatives), so that a cached
// value is reused only for the very same input.
inline int KeyWords(const double& x, uint64_t* out) {
  std::memcpy(out, &x, sizeof(double));
  return 1;
}
inline int KeyWords(const ceres::Jet<double, 6>& x, uint64_t* out) {
  std::memcpy(out, &x.a, sizeof(double));
  for (int i = 0; i < 6; ++i) std::memcpy(out + 1 + i, &x.v[i], sizeof(double));
  return 7;
}

// A value computed from the parameters once per evaluation and shared by the residual
// blocks that need it: Ceres evaluates every block of a problem at the same parameters in
// turn (one thread). A lookup compares the bits of the parameters the value depends on
// (p[first] .. p[first + count - 1]): a hit returns what the computation gave for them, so
// the results are those of computing it in every block.
template <template <typename> class Value>
struct SharedPerEvaluation {
  template <typename T>
  struct Slot {
    bool valid = false;
    uint64_t key[6 * 7] = {};
    Value<T> value;
  };
  Slot<double> d;
  Slot<ceres::Jet<double, 6>> j;

  // The slot's value for p, computed by compute(p, &value) when it holds another's; null
  // for a type that has no slot (the caller computes).
  template <typename T, typename F>
  const Value<T>* Get(const T* p, int first, int count, F&& compute) {
    if constexpr (std::is_same_v<T, double> || std::is_same_v<T, ceres::Jet<double, 6>>) {
      Slot<T>& slot = [&]() -> Slot<T>& {
        if constexpr (std::is_same_v<T, double>) return d;
        else return j;
      }();
      uint64_t key[6 * 7];
      int n = 0;
      for (int i = first; i < first + count; ++i) n += KeyWords(p[i], key + n);
      if (!slot.valid || std::memcmp(slot.key, key, n * sizeof(uint64_t)) != 0) {
        compute(p, &slot.value);
        std::memcpy(slot.key, key, n * sizeof(uint64_t));
        slot.valid = true;
      }
      return &slot.value;
    } else {
      return nullptr;
    }
  }
};

// The yaw's cosine and sine.
template <typename T>
struct YawTrig {
  T c, s;
};
using YawShared = SharedPerEvaluation<YawTrig>;

template <typename T>
void ComputeYawTrig(const T* p, YawTrig<T>* out) {
  using std::cos;
  using std::sin;
  out->c = cos(p[2]), out->s = sin(p[2]);
}

// Parameters p: cx, cy, yaw (rad), size_x, size_y, size_z; the box stands on z = 0.
// `yaw`: the problem's shared cosine and sine of the yaw (null: computed here).
template <typename T>
void ToBoxFrame(const T* p, const Eigen::Vector3d& q, T* l, YawShared* yaw = nullptr) {
  T c, s;
  if (const YawTrig<T>* cs =
          yaw ? yaw->Get(p, 2, 1, [](const T* x, YawTrig<T>* v) { ComputeYawTrig(x, v); }) : nullptr) {
    c = cs->c, s = cs->s;
  } else {
    YawTrig<T> local;
    ComputeYawTrig(p, &local);
    c = local.c, s = local.s;
  }
  const T dx = T(q.x()) - p[0], dy = T(q.y()) - p[1];
  l[0] = c * dx + s * dy;
  l[1] = -s * dx + c * dy;
  l[2] = T(q.z());
}

// Distance (as a 3-vector) from a point to the nearest visible face rectangle.
struct SurfaceCost {
  SurfaceCost(const Eigen::Vector3d& q, int faces, double excess_weight = 1.0, double scale = 1.0,
              std::shared_ptr<YawShared> yaw = nullptr)
      : q_(q), faces_(faces), w_(excess_weight), s_(scale), yaw_(std::move(yaw)) {}
  template <typename T>
  bool operator()(const T* p, T* r) const {
    T l[3];
    ToBoxFrame(p, q_, l, yaw_.get());
    const T hx = p[3] / T(2), hy = p[4] / T(2), h = p[5];
    const T ez = l[2] > h ? l[2] - h : (l[2] < T(0) ? -l[2] : T(0));
    bool first = true;
    T best(0);
    auto consider = [&](const T& a, const T& b, const T& e) {
      const T n2 = a * a + b * b + e * e;
      if (first || n2 < best) {
        first = false;
        best = n2;
        r[0] = T(s_) * a, r[1] = T(s_ * w_) * b, r[2] = T(s_ * w_) * e;
      }
    };
    if (faces_ & kPosX) consider(l[0] - hx, Excess(l[1], hy), ez);
    if (faces_ & kNegX) consider(-l[0] - hx, Excess(l[1], hy), ez);
    if (faces_ & kPosY) consider(l[1] - hy, Excess(l[0], hx), ez);
    if (faces_ & kNegY) consider(-l[1] - hy, Excess(l[0], hx), ez);
    if (faces_ & kTop) consider(l[2] - h, Excess(l[0], hx), Excess(l[1], hy));
    return true;
  }
  Eigen::Vector3d q_;
  int faces_;
  double w_, s_;
  std::shared_ptr<YawShared> yaw_;
};

// Length (m) of the segment origin -> end that lies inside the box (slab method).
template <typename T>
T InsideLength(const T* p, const Eigen::Vector3d& origin, const Eigen::Vector3d& end, YawShared* yaw = nullptr) {
  T o[3], e[3];
  ToBoxFrame(p, origin, o, yaw);
  ToBoxFrame(p, end, e, yaw);
  const T lo[3] = {-p[3] / T(2), -p[4] / T(2), T(0)};
  const T hi[3] = {p[3] / T(2), p[4] / T(2), p[5]};
  T t0(0), t1(1);
  for (int i = 0; i < 3; ++i) {
    const T v = e[i] - o[i];
    if (ceres::abs(v) < T(1e-12)) {
      if (o[i] < lo[i] || o[i] > hi[i]) return T(0);
      continue;
    }
    T a = (lo[i] - o[i]) / v, b = (hi[i] - o[i]) / v;
    if (a > b) std::swap(a, b);
    if (a > t0) t0 = a;
    if (b < t1) t1 = b;
  }
  if (!(t1 > t0)) return T(0);
  return (t1 - t0) * T((end - origin).norm());
}

struct FreeSpaceCost {
  FreeSpaceCost(const Eigen::Vector3d& o, const Eigen::Vector3d& e, double w, std::shared_ptr<YawShared> yaw = nullptr)
      : o_(o), e_(e), w_(w), yaw_(std::move(yaw)) {}
  template <typename T>
  bool operator()(const T* p, T* r) const {
    r[0] = T(w_) * InsideLength(p, o_, e_, yaw_.get());
    return true;
  }
  Eigen::Vector3d o_, e_;
  double w_;
  std::shared_ptr<YawShared> yaw_;
};

// A floor point the cameras see cannot lie under the box (no point under a solid box on
// the floor is visible): how deep it lies inside the footprint beyond `margin` (m, the
// distance to the nearest side), times `w`; 0 outside.
struct SeenFloorCost {
  SeenFloorCost(const Eigen::Vector3d& q, double margin, double w, std::shared_ptr<YawShared> yaw = nullptr)
      : q_(q), m_(margin), w_(w), yaw_(std::move(yaw)) {}
  template <typename T>
  bool operator()(const T* p, T* r) const {
    T l[3];
    ToBoxFrame(p, q_, l, yaw_.get());
    const T dx = p[3] / T(2) - ceres::abs(l[0]), dy = p[4] / T(2) - ceres::abs(l[1]);
    const T depth = dx < dy ? dx : dy;
    r[0] = depth > T(m_) ? T(w_) * (depth - T(m_)) : T(0);
    return true;
  }
  Eigen::Vector3d q_;
  double m_, w_;
  std::shared_ptr<YawShared> yaw_;
};

// The value of a double or of a Ceres Jet.
inline double ValueOf(double x) { return x; }
template <typename J>
double ValueOf(const J& x) {
  return x.a;
}

// The box's 8 corners projected into one view and their convex hull: what every
// silhouette residual of that view needs at a parameter vector. ok: every corner lies in
// front of the camera.
template <typename T>
struct ProjectedBox {
  bool ok = false;
  T u[8], v[8];
  double uu[8], vv[8];  // their values
  int hull[16], h = 0;  // hull[0] == hull[h - 1]
};

// One view's projection, shared by all of its silhouette residuals: computed once per
// evaluation instead of once per outline pixel.
using SilhouetteShared = SharedPerEvaluation<ProjectedBox>;

// Distance (as a 2-vector, px, times `scale`) from a mask outline pixel to the outline
// of the projected box: the convex hull of its 8 projected corners.
struct SilhouetteCost {
  // `right`: project into the right view (centre `baseline` along the left camera's +x).
  // `shared`: the view's projection cache (null: computed per call).
  SilhouetteCost(const Eigen::Vector2d& px, const BoxFitContext& ctx, double scale, bool right = false,
                 std::shared_ptr<SilhouetteShared> shared = nullptr)
      : px_(px), Rt_(ctx.floor_to_camera_R.transpose()), o_(ctx.floor_origin), fx_(ctx.fx), fy_(ctx.fy),
        cx_(right ? ctx.cx_right : ctx.cx), cy_(ctx.cy), scale_(scale), shared_(std::move(shared)) {
    if (right) o_.x() -= ctx.baseline;
  }

  template <typename T>
  void Project(const T* p, ProjectedBox<T>* pb) const {
    using std::cos;
    using std::sin;
    pb->ok = false;
    const T c = cos(p[2]), s = sin(p[2]);
    const T hx = p[3] / T(2), hy = p[4] / T(2);
    T* u = pb->u;
    T* v = pb->v;
    const double sx[4] = {-1, 1, 1, -1}, sy[4] = {-1, -1, 1, 1};
    for (int k = 0; k < 8; ++k) {
      const T lx = T(sx[k % 4]) * hx, ly = T(sy[k % 4]) * hy;
      const T xf[3] = {p[0] + c * lx - s * ly, p[1] + s * lx + c * ly, k < 4 ? T(0) : p[5]};
      T xc[3];
      for (int i = 0; i < 3; ++i)
        xc[i] = T(Rt_(i, 0)) * xf[0] + T(Rt_(i, 1)) * xf[1] + T(Rt_(i, 2)) * xf[2] + T(o_[i]);
      if (!(xc[2] > T(1e-6))) return;
      u[k] = T(fx_) * xc[0] / xc[2] + T(cx_);
      v[k] = T(fy_) * xc[1] / xc[2] + T(cy_);
    }
    // The hull and the nearest edge depend on the corners' values only (a Jet compares by
    // its value): find them in double, mirroring the Jet arithmetic's value exactly (its
    // quotient is a * (1 / b)), then take the residual of that one edge in T. The result
    // is bit-identical to doing it all in T, at a fraction of the Jet operations.
    double* uu = pb->uu;
    double* vv = pb->vv;
    for (int k = 0; k < 8; ++k) uu[k] = ValueOf(u[k]), vv[k] = ValueOf(v[k]);
    // Convex hull (monotone chain) of the 8 projected corners.
    int idx[8] = {0, 1, 2, 3, 4, 5, 6, 7};
    std::sort(idx, idx + 8, [&](int a, int b) { return uu[a] < uu[b] || (!(uu[b] < uu[a]) && vv[a] < vv[b]); });
    auto cross = [&](int o, int a, int b) {
      return (uu[a] - uu[o]) * (vv[b] - vv[o]) - (vv[a] - vv[o]) * (uu[b] - uu[o]);
    };
    int* hull = pb->hull;
    int h = 0;
    for (int i = 0; i < 8; ++i) {
      while (h >= 2 && !(cross(hull[h - 2], hull[h - 1], idx[i]) > 0)) --h;
      hull[h++] = idx[i];
    }
    for (int i = 6, lo = h + 1; i >= 0; --i) {
      while (h >= lo && !(cross(hull[h - 2], hull[h - 1], idx[i]) > 0)) --h;
      hull[h++] = idx[i];
    }
    pb->h = h;
    pb->ok = true;
  }

  template <typename T>
  bool operator()(const T* p, T* r) const {
    // The view's projection at p: from the shared cache, else computed here (`local` is
    // only built then: 16 Jets a call).
    const ProjectedBox<T>* shared =
        shared_ ? shared_->Get(p, 0, 6, [this](const T* x, ProjectedBox<T>* pb) { Project(x, pb); }) : nullptr;
    std::optional<ProjectedBox<T>> local;
    if (!shared) Project(p, &local.emplace());
    const ProjectedBox<T>& pb = shared ? *shared : *local;
    if (!pb.ok) return false;
    const T* u = pb.u;
    const T* v = pb.v;
    const double* uu = pb.uu;
    const double* vv = pb.vv;
    const int* hull = pb.hull;
    const int h = pb.h;
    // Nearest point on the hull's edges.
    const double qx = px_.x(), qy = px_.y();
    int best_edge = -1;
    double best = 0;
    for (int e = 0; e + 1 < h; ++e) {
      const int a = hull[e], b = hull[e + 1];
      const double ex = uu[b] - uu[a], ey = vv[b] - vv[a];
      const double len2 = ex * ex + ey * ey;
      if (!(len2 > 1e-12)) continue;
      const double num = (qx - uu[a]) * ex + (qy - vv[a]) * ey;
      double t = std::is_same_v<T, double> ? num / len2 : num * (1.0 / len2);
      if (t < 0) t = 0;
      if (t > 1) t = 1;
      const double dx = qx - (uu[a] + t * ex), dy = qy - (vv[a] + t * ey);
      const double d2 = dx * dx + dy * dy;
      if (best_edge < 0 || d2 < best) best_edge = e, best = d2;
    }
    if (best_edge < 0) {
      r[0] = r[1] = T(0);
      return true;
    }
    const int a = hull[best_edge], b = hull[best_edge + 1];
    const T ex = u[b] - u[a], ey = v[b] - v[a];
    const T len2 = ex * ex + ey * ey;
    T t = ((T(qx) - u[a]) * ex + (T(qy) - v[a]) * ey) / len2;
    if (t < T(0)) t = T(0);
    if (t > T(1)) t = T(1);
    r[0] = T(scale_) * (T(qx) - (u[a] + t * ex));
    r[1] = T(scale_) * (T(qy) - (v[a] + t * ey));
    return true;
  }
  Eigen::Vector2d px_;
  Eigen::Matrix3d Rt_;
  Eigen::Vector3d o_;
  double fx_, fy_, cx_, cy_, scale_;
  std::shared_ptr<SilhouetteShared> shared_;
};

// Signed distance (px, times `scale`) from an image edge found near a model edge to that
// model edge's projection (the line through its two projected corners).
struct EdgeCost {
  EdgeCost(const EdgeTarget& t, const BoxView& view, double scale)
      : a_(kBoxEdges[t.edge][0]), b_(kBoxEdges[t.edge][1]), px_(t.px), view_(view), scale_(scale) {}
  template <typename T>
  void Corner(const T* p, int k, T* u, T* v) const {
    using std::cos;
    using std::sin;
    const double sx[4] = {-1, 1, 1, -1}, sy[4] = {-1, -1, 1, 1};
    const T c = cos(p[2]), s = sin(p[2]);
    const T lx = T(sx[k % 4]) * p[3] / T(2), ly = T(sy[k % 4]) * p[4] / T(2);
    const T xf[3] = {p[0] + c * lx - s * ly, p[1] + s * lx + c * ly, k < 4 ? T(0) : p[5]};
    T xc[3];
    for (int i = 0; i < 3; ++i)
      xc[i] = T(view_.Rt(i, 0)) * xf[0] + T(view_.Rt(i, 1)) * xf[1] + T(view_.Rt(i, 2)) * xf[2] + T(view_.origin[i]);
    *u = T(view_.fx) * xc[0] / xc[2] + T(view_.cx);
    *v = T(view_.fy) * xc[1] / xc[2] + T(view_.cy);
  }
  template <typename T>
  bool operator()(const T* p, T* r) const {
    T ua, va, ub, vb;
    Corner(p, a_, &ua, &va);
    Corner(p, b_, &ub, &vb);
    const T dx = ub - ua, dy = vb - va;
    const T len = ceres::sqrt(dx * dx + dy * dy);
    if (!(len > T(1e-9))) return false;
    r[0] = T(scale_) * ((T(px_.x()) - ua) * dy - (T(px_.y()) - va) * dx) / len;
    return true;
  }
  int a_, b_;
  Eigen::Vector2d px_;
  BoxView view_;
  double scale_;
};

// Residual scales once the fit is whitened (edge rounds): each residual divided by its
// own 1-sigma, so that the covariance is the parameters' own.
struct Whitening {
  double point_sigma = 0.002;  // m
  double edge_sigma = 0.5;     // px
  double silhouette_sigma = 2.5;  // px
  double silhouette_weight = 0.25;
  double correlated_points = 9.0;
  double loss_sigmas = 2.5;
  const std::vector<EdgeTarget>* edges = nullptr;
  const std::array<BoxView, 2>* views = nullptr;
};

Box BoxFromParams(const double* p) {
  Box b;
  b.cx = p[0], b.cy = p[1], b.yaw_deg = Rad2Deg(p[2]);
  b.size_x = p[3], b.size_y = p[4], b.size_z = p[5];
  return b;
}

// The left image's outline of the box (the convex hull of its projected corners); empty
// when a corner lies behind the camera.
std::vector<cv::Point2f> ProjectedOutline(const double* p, const BoxFitContext& ctx) {
  std::vector<cv::Point2f> px, hull;
  for (const auto& c : BoxFromParams(p).Corners()) {
    const Eigen::Vector3d x = ctx.floor_to_camera_R.transpose() * c + ctx.floor_origin;
    if (x.z() <= 1e-6) return {};
    px.emplace_back(static_cast<float>(ctx.fx * x.x() / x.z() + ctx.cx), static_cast<float>(ctx.fy * x.y() / x.z() + ctx.cy));
  }
  cv::convexHull(px, hull);
  return hull;
}

// How far (px) the outline moves, at most, between two boxes.
double OutlineShift(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b) {
  double m = 0;
  for (const auto& q : a) m = std::max(m, std::abs(cv::pointPolygonTest(b, q, true)));
  for (const auto& q : b) m = std::max(m, std::abs(cv::pointPolygonTest(a, q, true)));
  return m;
}

// The edge term of horizontal extent k (3: size_x, 4: size_y): each of its two faces is
// placed by the outline to edge_px, so the extent to edge_px / s per face, s the
// outline's shift (px per m) when that face alone moves. A face the left view cannot
// see moves the outline little or not at all: an extent seen end-on is unknown (at most
// `cap`, m) instead of the depth's edge term a frontal view would give.
double ExtentEdgeSigma(const double* p, int k, const BoxFitContext& ctx, double edge_px, double cap) {
  const std::vector<cv::Point2f> base = ProjectedOutline(p, ctx);
  if (base.empty()) return cap;
  const double delta = 0.005;
  const double c = std::cos(p[2]), s = std::sin(p[2]);
  const Eigen::Vector2d axis = k == 3 ? Eigen::Vector2d(c, s) : Eigen::Vector2d(-s, c);
  double var = 0;
  for (int side : {-1, 1}) {
    double q[6];
    std::copy(p, p + 6, q);
    q[k] += delta;  // the face on `side` moves out by delta, the other stays
    q[0] += side * axis.x() * delta / 2;
    q[1] += side * axis.y() * delta / 2;
    const std::vector<cv::Point2f> moved = ProjectedOutline(q, ctx);
    const double px_per_m = moved.empty() ? 0.0 : OutlineShift(base, moved) / delta;
    const double face = px_per_m > 0 ? std::min(cap, edge_px / px_per_m) : cap;
    var += face * face;
  }
  return std::min(cap, std::sqrt(var));
}

// Faces whose outward normal looks towards either camera.
int VisibleFaces(const double* p, const BoxFitContext& ctx) {
  const double c = std::cos(p[2]), s = std::sin(p[2]);
  const Eigen::Vector3d ex(c, s, 0), ey(-s, c, 0), ctr(p[0], p[1], p[5] / 2);
  const struct {
    int bit;
    Eigen::Vector3d n;
    double half;
  } faces[5] = {{kPosX, ex, p[3] / 2}, {kNegX, -ex, p[3] / 2}, {kPosY, ey, p[4] / 2},
                {kNegY, -ey, p[4] / 2}, {kTop, Eigen::Vector3d::UnitZ(), p[5] / 2}};
  int bits = 0;
  for (const auto& f : faces) {
    const Eigen::Vector3d fc = ctr + f.half * f.n;
    if ((ctx.left_center - fc).dot(f.n) > 0 || (ctx.right_center - fc).dot(f.n) > 0) bits |= f.bit;
  }
  return bits;
}

// One Ceres solve from one initial box: the problem (kept for the covariance) and what
// it reached.
// The parameters live on the heap: the problem refers to them by address, and an Attempt
// is moved (a better round replaces the last) with its problem.
struct Attempt {
  std::unique_ptr<double[]> storage{new double[6]{0, 0, 0, 0, 0, 0}};
  double* p = storage.get();
  std::unique_ptr<ceres::Problem> problem;
  int faces = 0, rays = 0, silhouette_points = 0, iterations = 0;
  double initial_cost = 0, final_cost = 0, silhouette_rms_px = 0, silhouette_scale_px = 0;
  bool finite = false;
  bool seen_floor = false;  // with BoxFitContext::seen_floor kept out of the footprint (SeenFloorCost)
  bool abandoned = false;   // stopped early: it could not be kept (Solve's abandon_above)
};

// Stops a solve that, `after` iterations in, still costs over `limit`: a second start
// that cannot come to be kept (Attempt::abandoned).
class AbandonAbove : public ceres::IterationCallback {
 public:
  AbandonAbove(int after, double limit) : after_(after), limit_(limit) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    return s.iteration >= after_ && s.cost > limit_ ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }

 private:
  int after_;
  double limit_;
};

// `abandon_above` > 0: give up (Attempt::abandoned) when the cost is still above it after
// BoxFitOptions::diagonal_abandon_after iterations.
void Solve(Attempt* a, const std::vector<Eigen::Vector3d>& pts, const std::vector<Eigen::Vector3d>& floor,
           const BoxFitContext& ctx, const BoxFitOptions& options, double px_to_m, const Whitening* w = nullptr,
           double abandon_above = 0) {
  double* p = a->p;
  a->faces = VisibleFaces(p, ctx);
  a->problem = std::make_unique<ceres::Problem>();
  ceres::Problem& problem = *a->problem;
  // Unwhitened (no edges): residuals in metres, the loss at loss_scale. Whitened: every
  // residual in its own sigmas, the loss at loss_sigmas.
  auto make_loss = [&]() -> ceres::LossFunction* {
    const double scale = w ? w->loss_sigmas : options.loss_scale;
    if (options.loss == "cauchy") return new ceres::CauchyLoss(scale);
    if (options.loss == "huber") return new ceres::HuberLoss(scale);
    return nullptr;
  };
  const double point_scale = w ? 1.0 / (w->point_sigma * std::sqrt(w->correlated_points)) : 1.0;
  const auto yaw = options.share_per_evaluation ? std::make_shared<YawShared>() : nullptr;
  for (const auto& q : pts) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SurfaceCost, 3, 6>(new SurfaceCost(
                                 q, a->faces, ctx.silhouette.empty() ? 1.0 : options.edge_excess_weight, point_scale,
                                 yaw)),
                             make_loss(), p);
  }

  // Silhouette: the mask's outline against the projected box's.
  const double sil_scale = w ? w->silhouette_weight / w->silhouette_sigma : options.silhouette_weight * px_to_m;
  if (!ctx.silhouette.empty() && sil_scale > 0) {
    const size_t sstep = (ctx.silhouette.size() + options.max_silhouette_points - 1) / options.max_silhouette_points;
    const auto shared_left = options.share_per_evaluation ? std::make_shared<SilhouetteShared>() : nullptr;
    const auto shared_right = options.share_per_evaluation ? std::make_shared<SilhouetteShared>() : nullptr;
    for (size_t i = 0; i < ctx.silhouette.size(); i += sstep) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SilhouetteCost, 2, 6>(
                                   new SilhouetteCost(ctx.silhouette[i], ctx, sil_scale, false, shared_left)),
                               make_loss(), p);
      ++a->silhouette_points;
    }
    const size_t rstep =
        (ctx.silhouette_right.size() + options.max_silhouette_points - 1) / options.max_silhouette_points;
    for (size_t i = 0; i < ctx.silhouette_right.size(); i += std::max<size_t>(1, rstep)) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SilhouetteCost, 2, 6>(
                                   new SilhouetteCost(ctx.silhouette_right[i], ctx, sil_scale, true, shared_right)),
                               make_loss(), p);
      ++a->silhouette_points;
    }
  }

  // Image edges: each found edge point onto its model edge's projection.
  if (w && w->edges)
    for (const EdgeTarget& t : *w->edges)
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<EdgeCost, 1, 6>(
                                   new EdgeCost(t, (*w->views)[t.view], 1.0 / w->edge_sigma)),
                               make_loss(), p);

  // Free-space rays: floor points whose ray from the left camera passes near the box.
  if (!w && options.free_space && options.max_rays > 0) {
    const double m = options.free_space_margin;
    double grown[6] = {p[0], p[1], p[2], p[3] + 2 * m, p[4] + 2 * m, p[5] + m};
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> rays;
    for (const auto& f : floor) {
      const Eigen::Vector3d dir = f - ctx.left_center;
      const double len = dir.norm();
      if (len <= options.free_space_stop) continue;
      const Eigen::Vector3d end = ctx.left_center + dir * ((len - options.free_space_stop) / len);
      if (InsideLength<double>(grown, ctx.left_center, end) > 0) rays.emplace_back(ctx.left_center, end);
    }
    const size_t rstep = rays.empty() ? 1 : (rays.size() + options.max_rays - 1) / options.max_rays;
    for (size_t i = 0; i < rays.size(); i += rstep) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<FreeSpaceCost, 1, 6>(
                                   new FreeSpaceCost(rays[i].first, rays[i].second, options.free_space_weight, yaw)),
                               make_loss(), p);
      ++a->rays;
    }
  }
  // The seen floor inside the obstacle's region (subsampled): none lies under the box.
  if (a->seen_floor && !w && options.max_seen_floor_points > 0) {
    const size_t n = ctx.seen_floor.size();
    const size_t fstep = (n + options.max_seen_floor_points - 1) / options.max_seen_floor_points;
    for (size_t i = 0; i < n; i += fstep) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SeenFloorCost, 1, 6>(new SeenFloorCost(
                                   ctx.seen_floor[i], ctx.seen_floor_margin, options.seen_floor_weight, yaw)),
                               make_loss(), p);
    }
  }
  for (int k = 3; k < 6; ++k) problem.SetParameterLowerBound(p, k, 1e-3);

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = options.max_iterations;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  AbandonAbove abandon(options.diagonal_abandon_after, abandon_above);
  if (abandon_above > 0) so.callbacks.push_back(&abandon);
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  a->abandoned = summary.termination_type == ceres::USER_FAILURE;
  a->iterations = static_cast<int>(summary.iterations.size());
  a->initial_cost = summary.initial_cost;
  a->final_cost = summary.final_cost;
  a->finite = std::all_of(p, p + 6, [](double v) { return std::isfinite(v); });
  if (a->finite && a->silhouette_points > 0) {
    double ss = 0;
    int n = 0;
    const size_t sstep = (ctx.silhouette.size() + options.max_silhouette_points - 1) / options.max_silhouette_points;
    std::vector<double> dist;
    dist.reserve(ctx.silhouette.size() / sstep + 1);
    for (size_t i = 0; i < ctx.silhouette.size(); i += sstep) {
      double r[2];
      if (!SilhouetteCost(ctx.silhouette[i], ctx, 1.0)(p, r)) continue;
      const double d2 = r[0] * r[0] + r[1] * r[1];
      ss += d2, ++n;
      dist.push_back(std::sqrt(d2));
    }
    a->silhouette_rms_px = n ? std::sqrt(ss / n) : 0;
    a->silhouette_scale_px = n ? QuantileNearest(dist, 0.5) / 0.6745 : 0;
  }
}

// Robust scale (1.4826 MAD about 0) of the points' distances to the box's visible faces (m).
double PointSigma(const std::vector<Eigen::Vector3d>& pts, int faces, const double* p) {
  std::vector<double> d;
  d.reserve(pts.size());
  for (const auto& q : pts) {
    double r[3];
    SurfaceCost(q, faces)(p, r);
    d.push_back(std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]));
  }
  return std::max(2e-4, 1.4826 * Median(d));
}

// Robust scale of the edge targets' distances to their model edges (px).
double EdgeSigma(const std::vector<EdgeTarget>& edges, const std::array<BoxView, 2>& views, const double* p) {
  std::vector<double> d;
  d.reserve(edges.size());
  for (const EdgeTarget& t : edges) {
    double r;
    if (EdgeCost(t, views[t.view], 1.0)(p, &r)) d.push_back(std::abs(r));
  }
  return d.empty() ? 0.5 : std::max(0.1, 1.4826 * Median(d));
}

// A box start turned by `turn` (rad) about the initial box's centre: the points' extents
// in that frame, their mid-range its centre; the initial height.
void DiagonalStart(const std::vector<Eigen::Vector3d>& pts, const double* init, double turn, double* p) {
  const double yaw = init[2] + turn, c = std::cos(yaw), s = std::sin(yaw);
  double lo[2] = {HUGE_VAL, HUGE_VAL}, hi[2] = {-HUGE_VAL, -HUGE_VAL};
  for (const auto& q : pts) {
    const double dx = q.x() - init[0], dy = q.y() - init[1];
    const double uv[2] = {c * dx + s * dy, -s * dx + c * dy};
    for (int k = 0; k < 2; ++k) lo[k] = std::min(lo[k], uv[k]), hi[k] = std::max(hi[k], uv[k]);
  }
  const double mu = 0.5 * (lo[0] + hi[0]), mv = 0.5 * (lo[1] + hi[1]);
  p[0] = init[0] + c * mu - s * mv, p[1] = init[1] + s * mu + c * mv, p[2] = yaw;
  p[3] = std::max(1e-3, hi[0] - lo[0]), p[4] = std::max(1e-3, hi[1] - lo[1]), p[5] = init[5];
}

// A second initial box from the silhouette alone, for when the cluster covers only part
// of the obstacle (an edge, a lit face): centred where the ray through the outline's
// centroid meets the plane at half the initial height, as wide as the outline.
bool InitFromSilhouette(const BoxFitContext& ctx, const double* p0, double* p) {
  if (ctx.silhouette.empty()) return false;
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  double umin = 1e300, umax = -1e300;
  for (const auto& s : ctx.silhouette) {
    c += s;
    umin = std::min(umin, s.x()), umax = std::max(umax, s.x());
  }
  c /= static_cast<double>(ctx.silhouette.size());
  // Floor frame: x_f = R (x_c - origin), the camera centre is left_center.
  const Eigen::Matrix3d R = ctx.floor_to_camera_R;
  const Eigen::Vector3d dc((c.x() - ctx.cx) / ctx.fx, (c.y() - ctx.cy) / ctx.fy, 1.0);
  const Eigen::Vector3d df = R * dc;
  const double z = p0[5] / 2;
  if (!(std::abs(df.z()) > 1e-9)) return false;
  const double t = (z - ctx.left_center.z()) / df.z();
  if (!(t > 0)) return false;
  const Eigen::Vector3d x = ctx.left_center + t * df;
  const double w = (umax - umin) * t / ctx.fx;  // camera depth of the centre is t (dc.z = 1)
  if (!(w > 1e-3)) return false;
  p[0] = x.x(), p[1] = x.y(), p[2] = p0[2];
  p[3] = w, p[4] = 0.5 * w, p[5] = p0[5];
  return true;
}

}  // namespace

BoxFitResult FitBox(const std::vector<Eigen::Vector3d>& obstacle, const std::vector<Eigen::Vector3d>& floor,
                    const BoxFitContext& ctx, const BoxFitOptions& options) {
  options.Check();
  StageTimer timer;
  BoxFitResult res;
  if (obstacle.size() < 10) {
    res.reason = "too few obstacle points for a box (" + std::to_string(obstacle.size()) + ")";
    res.ms = timer.ms();
    return res;
  }
  const size_t step = (obstacle.size() + options.max_points - 1) / options.max_points;
  std::vector<Eigen::Vector3d> pts;
  for (size_t i = 0; i < obstacle.size(); i += step) pts.push_back(obstacle[i]);
  res.points = static_cast<int>(pts.size());

  // Initial box: minimum-area rectangle of the footprint (mm, for float precision)
  // and a high percentile of the heights (the top face, not its outliers).
  std::vector<cv::Point2f> xy;
  std::vector<double> z;
  double depth_sum = 0;
  for (const auto& q : pts) {
    xy.emplace_back(static_cast<float>(q.x() * 1000), static_cast<float>(q.y() * 1000));
    z.push_back(q.z());
    depth_sum += (q - ctx.left_center).norm();
  }
  res.mean_depth = depth_sum / pts.size();
  const cv::RotatedRect rr = cv::minAreaRect(xy);
  cv::Point2f corner[4];
  rr.points(corner);
  const cv::Point2f e1 = corner[1] - corner[0], e2 = corner[2] - corner[1];
  Attempt first;
  double* p0 = first.p;
  p0[0] = rr.center.x / 1000.0, p0[1] = rr.center.y / 1000.0, p0[2] = std::atan2(e1.y, e1.x);
  p0[3] = std::max(1e-3, std::hypot(e1.x, e1.y) / 1000.0), p0[4] = std::max(1e-3, std::hypot(e2.x, e2.y) / 1000.0);
  p0[5] = std::max(1e-3, QuantileNearest(z, options.height_percentile));
  res.initial = BoxFromParams(p0);
  double init[6];
  std::copy(p0, p0 + 6, init);

  const double px_to_m = res.mean_depth / ctx.focal;
  auto note = [&res](const char* name, const Attempt& a) {
    res.solves.push_back({name, a.finite, a.abandoned, a.final_cost, a.silhouette_rms_px, BoxFromParams(a.p)});
  };
  Solve(&first, pts, floor, ctx, options, px_to_m);
  note("first", first);
  if (options.diagonal_start_deg > 0) {
    Attempt turned;
    DiagonalStart(pts, init, Deg2Rad(options.diagonal_start_deg), turned.p);
    double start[6];
    std::copy(turned.p, turned.p + 6, start);
    const double abandon_above = first.finite ? options.diagonal_abandon_ratio * first.final_cost : 0.0;
    Solve(&turned, pts, floor, ctx, options, px_to_m, nullptr, abandon_above);
    note("diagonal", turned);
    res.diagonal_abandoned = turned.abandoned;
    if (!turned.abandoned && turned.finite &&
        (!first.finite || turned.final_cost < options.diagonal_gain * first.final_cost)) {
      std::swap(first, turned);
      std::copy(start, start + 6, init);  // the floor refit starts from the start that won
      res.diagonal = true;
    }
  }
  Attempt* best = &first;

  // Restarts when the fit does not explain the silhouette (a local minimum: the cluster
  // was only part of the box): from the silhouette's own box, and that turned 90 deg.
  Attempt restarts[2];
  std::optional<int> first_floor;  // the seen floor under the first fit, once counted
  if (options.restart_silhouette_px > 0 && first.silhouette_points > 0 &&
      (!first.finite || first.silhouette_rms_px > options.restart_silhouette_px)) {
    double ps[6];
    if (InitFromSilhouette(ctx, init, ps)) {
      for (int k = 0; k < 2; ++k) {
        std::copy(ps, ps + 6, restarts[k].p);
        if (k == 1) restarts[k].p[2] += kPi / 2;
        Solve(&restarts[k], pts, floor, ctx, options, px_to_m);
        note("restart", restarts[k]);
        ++res.restarts;
        // A restart must explain the outline clearly better, not just a little: a mask
        // with a shadow or a hole in it also leaves a good fit some px off.
        if (!restarts[k].finite ||
            (best->finite && !(restarts[k].silhouette_rms_px < options.restart_gain * best->silhouette_rms_px)))
          continue;
        // A restart with more seen floor under it than the first fit hugs a region that
        // holds floor.
        if (options.restart_floor_veto && ctx.seen_floor_under && first.finite) {
          const int under = ctx.seen_floor_under(BoxFromParams(restarts[k].p));
          if (under > 0) {
            if (!first_floor) first_floor = ctx.seen_floor_under(BoxFromParams(first.p));
            if (under > *first_floor) {
              ++res.restarts_on_floor;
              continue;
            }
          }
        }
        best = &restarts[k];
      }
    }
    res.restarted = best != &first;
  }

  // A fit that stands on floor the cameras see (its region holds floor): solve again from
  // the initial box with the seen floor in the region kept out of its footprint, and keep
  // that when it no longer does.
  Attempt floor_fit;
  if (options.seen_floor_refit && ctx.seen_floor_under && !ctx.seen_floor.empty() && best->finite) {
    const int under =
        best == &first && first_floor ? *first_floor : ctx.seen_floor_under(BoxFromParams(best->p));
    if (under > 0) {
      std::copy(init, init + 6, floor_fit.p);
      floor_fit.seen_floor = true;
      Solve(&floor_fit, pts, floor, ctx, options, px_to_m);
      note("floor_refit", floor_fit);
      res.floor_refit_under = {under, floor_fit.finite ? ctx.seen_floor_under(BoxFromParams(floor_fit.p)) : -1};
      const double* b = floor_fit.p;
      if (floor_fit.finite && res.floor_refit_under[1] == 0 && std::min(b[3], b[4]) > 2 * ctx.seen_floor_margin) {
        // How far the refit moved each of its extents from the fit to the region (the
        // region's fit's extents paired by yaw: turned by more than 45 deg, its x is the
        // refit's y): the region was partly wrong, and by about that.
        const double* a = best->p;
        const bool turned = std::abs(std::remainder(b[2] - a[2], kPi)) > kPi / 4;
        res.floor_refit_shift = turned ? std::array<double, 2>{std::abs(a[4] - b[3]), std::abs(a[3] - b[4])}
                                       : std::array<double, 2>{std::abs(a[3] - b[3]), std::abs(a[4] - b[4])};
        best = &floor_fit;
        res.floor_refit = true;
        res.restarted = false;
      }
    }
  }
  double* p = best->p;
  res.visible_faces = __builtin_popcount(best->faces);
  res.rays = best->rays;
  res.silhouette_points = best->silhouette_points;
  res.iterations = best->iterations;
  res.initial_cost = best->initial_cost;
  res.final_cost = best->final_cost;
  res.silhouette_rms_px = best->silhouette_rms_px;
  res.silhouette_scale_px = best->silhouette_scale_px;
  if (!best->finite) {
    res.reason = "box fit diverged";
    res.ms = timer.ms();
    return res;
  }

  // Image edges: rounds of "find the image edges near the box's projected visible edges,
  // then solve with every residual whitened by its own robust scale".
  Attempt edge_fit;
  bool whitened = false;
  std::vector<EdgeTarget> edges;
  Whitening wt;
  if (ctx.edge_images[0] || ctx.edge_images[1]) {
    wt.views = &ctx.views;
    wt.silhouette_sigma = options.silhouette_sigma_px;
    wt.silhouette_weight = options.silhouette_weight_with_edges;
    wt.correlated_points = options.correlated_points;
    wt.loss_sigmas = options.edge_loss_sigmas;
    wt.point_sigma = PointSigma(pts, best->faces, p);
    std::copy(p, p + 6, edge_fit.p);
    edge_fit.faces = best->faces;
    for (double search : options.edge_search_px) {
      BoxParams bp;
      std::copy(edge_fit.p, edge_fit.p + 6, bp.begin());
      EdgeSearchOptions eo = ctx.edge_search;
      eo.search_px = search;
      EdgeSearchResult found = FindEdgeTargets(bp, ctx.views, ctx.edge_images, eo);
      if (static_cast<int>(found.targets.size()) < options.min_edge_targets) break;
      std::vector<EdgeTarget> round_edges = std::move(found.targets);
      wt.edges = &round_edges;
      wt.edge_sigma = EdgeSigma(round_edges, ctx.views, edge_fit.p);
      Attempt trial;
      std::copy(edge_fit.p, edge_fit.p + 6, trial.p);
      Solve(&trial, pts, floor, ctx, options, px_to_m, &wt);
      if (!trial.finite) break;
      edge_fit = std::move(trial);
      edges = std::move(round_edges);
      wt.edges = &edges;
      wt.point_sigma = PointSigma(pts, edge_fit.faces, edge_fit.p);
      wt.edge_sigma = EdgeSigma(edges, ctx.views, edge_fit.p);
      ++res.edge_rounds;
      whitened = true;
    }
    if (whitened) {
      // One more solve at the final scales: the problem the covariance is taken from.
      Attempt final_fit;
      std::copy(edge_fit.p, edge_fit.p + 6, final_fit.p);
      Solve(&final_fit, pts, floor, ctx, options, px_to_m, &wt);
      if (final_fit.finite) edge_fit = std::move(final_fit);
      best = &edge_fit;
      p = best->p;
      res.visible_faces = __builtin_popcount(best->faces);
      res.iterations += best->iterations;
      res.final_cost = best->final_cost;
      res.silhouette_rms_px = best->silhouette_rms_px;
      res.silhouette_scale_px = best->silhouette_scale_px;
      res.edge_targets = static_cast<int>(edges.size());
      res.edge_rms_px = EdgeSigma(edges, ctx.views, p);
    }
  }

  // Robust scale of the surface distances at the solution (MAD of the point distances).
  std::vector<double> dist;
  for (const auto& q : pts) {
    double r[3];
    SurfaceCost(q, best->faces)(p, r);
    dist.push_back(std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]));
  }
  res.residual_scale = std::max(1e-5, QuantileNearest(dist, 0.5) / 0.6745);

  if (options.covariance) {
    ceres::Covariance::Options co;
    co.num_threads = 1;
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = -1;  // pseudo-inverse if a direction is unobservable
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> blocks = {{p, p}};
    double C[36];
    if (cov.Compute(blocks, best->problem.get()) && cov.GetCovarianceBlock(p, p, C)) {
      // Whitened residuals: the covariance is the parameters' own; else the points' scale.
      const double s2 = whitened ? 1.0 : res.residual_scale * res.residual_scale * options.correlated_points;
      auto sd = [&](int k) { return std::sqrt(std::max(0.0, C[k * 6 + k] * s2)); };
      res.sigma_length_cov = sd(3), res.sigma_width_cov = sd(4), res.sigma_height_cov = sd(5);
      // Systematic terms: each of the two edges of an extent is placed to edge_sigma_px;
      // a height is a depth difference, disparity bias b gives Z^2 b / (f B).
      const double edge = std::sqrt(2.0) * options.edge_sigma_px * res.mean_depth / ctx.focal;
      const double bias = res.mean_depth * res.mean_depth * options.disparity_bias_px / (ctx.focal * ctx.baseline);
      // The floor under the box moves its height one for one; a baseline or focal error
      // scales every length.
      res.sigma_height_floor = ctx.floor_height_sigma;
      res.sigma_scale_rel = std::hypot(ctx.baseline_sigma_rel, ctx.focal_sigma_rel);
      auto total = [&](double cov_part, double sys, double size, double floor_part) {
        return std::sqrt(cov_part * cov_part + sys * sys + floor_part * floor_part +
                         std::pow(res.sigma_scale_rel * size, 2));
      };
      // With the outline's projection (a silhouette context), each extent's edge term is
      // its own: foreshortened or hidden faces place it worse than a frontal edge.
      double edge_x = edge, edge_y = edge;
      if (options.projected_edge_sigma && !ctx.silhouette.empty()) {
        edge_x = std::max(edge, ExtentEdgeSigma(p, 3, ctx, options.edge_sigma_px, options.max_edge_sigma));
        edge_y = std::max(edge, ExtentEdgeSigma(p, 4, ctx, options.edge_sigma_px, options.max_edge_sigma));
      }
      if (options.outline_sigma && !whitened && res.silhouette_points > 0) {
        const double excess2 = res.silhouette_scale_px * res.silhouette_scale_px -
                               options.silhouette_sigma_px * options.silhouette_sigma_px;
        res.sigma_outline = std::sqrt(std::max(0.0, excess2)) * res.mean_depth / ctx.focal;
      }
      res.sigma_length = std::hypot(total(res.sigma_length_cov, edge_x, p[3], 0.0), res.sigma_outline);
      res.sigma_width = std::hypot(total(res.sigma_width_cov, edge_y, p[4], 0.0), res.sigma_outline);
      // A fit kept out of the seen floor: half of how far that moved each extent.
      res.sigma_length = std::hypot(res.sigma_length, 0.5 * res.floor_refit_shift[0]);
      res.sigma_width = std::hypot(res.sigma_width, 0.5 * res.floor_refit_shift[1]);
      res.sigma_height = total(res.sigma_height_cov, bias, p[5], res.sigma_height_floor);
      res.covariance_ok = std::isfinite(res.sigma_length) && std::isfinite(res.sigma_width) &&
                          std::isfinite(res.sigma_height);
      if (!res.covariance_ok) res.sigma_length = res.sigma_width = res.sigma_height = 0;
    }
  }

  // Contract: size_x (length) >= size_y (width).
  if (p[4] > p[3]) {
    std::swap(p[3], p[4]);
    p[2] += kPi / 2;
    std::swap(res.sigma_length, res.sigma_width);
    std::swap(res.sigma_length_cov, res.sigma_width_cov);
    std::swap(res.floor_refit_shift[0], res.floor_refit_shift[1]);
  }
  p[2] = std::remainder(p[2], kPi);  // a box is symmetric under a half turn
  res.box = BoxFromParams(p);
  res.ok = true;
  res.ms = timer.ms();
  return res;
}

}  // namespace stepover::pipeline
