#include "pipeline/robust/box_edges.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/stats.h"

namespace stepover::pipeline {

const int kBoxEdges[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6},
                              {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};

namespace {
// Faces: -y, +x, +y, -x, top, bottom; each edge borders two of them.
enum Face { kNegY, kPosX, kPosY, kNegX, kTop, kBottom };
const int kEdgeFaces[12][2] = {{kNegY, kBottom}, {kPosX, kBottom}, {kPosY, kBottom}, {kNegX, kBottom},
                               {kNegY, kTop},    {kPosX, kTop},    {kPosY, kTop},    {kNegX, kTop},
                               {kNegY, kNegX},   {kNegY, kPosX},   {kPosX, kPosY},   {kPosY, kNegX}};
}  // namespace

void EdgeSearchOptions::Check() const {
  STEPOVER_CHECK_GT(search_px, 0.0);
  STEPOVER_CHECK_GT(sample_spacing_px, 0.0);
  STEPOVER_CHECK_GE(end_margin_frac, 0.0);
  STEPOVER_CHECK_LT(end_margin_frac, 0.5);
  STEPOVER_CHECK_GE(min_samples_per_edge, 1);
  STEPOVER_CHECK_GE(min_strength, 0.0);
  STEPOVER_CHECK_GE(min_relative_strength, 0.0);
  STEPOVER_CHECK_GE(smooth_sigma_px, 0.0);
}

bool BoxView::Project(const Eigen::Vector3d& x_floor, Eigen::Vector2d* px) const {
  const Eigen::Vector3d x = Rt * x_floor + origin;
  if (!(x.z() > 1e-6)) return false;
  *px = Eigen::Vector2d(fx * x.x() / x.z() + cx, fy * x.y() / x.z() + cy);
  return true;
}

std::array<Eigen::Vector3d, 8> BoxCorners(const BoxParams& p) {
  const double c = std::cos(p[2]), s = std::sin(p[2]), hx = p[3] / 2, hy = p[4] / 2;
  const double sx[4] = {-1, 1, 1, -1}, sy[4] = {-1, -1, 1, 1};
  std::array<Eigen::Vector3d, 8> out;
  for (int k = 0; k < 8; ++k) {
    const double lx = sx[k % 4] * hx, ly = sy[k % 4] * hy;
    out[k] = Eigen::Vector3d(p[0] + c * lx - s * ly, p[1] + s * lx + c * ly, k < 4 ? 0.0 : p[5]);
  }
  return out;
}

std::vector<int> VisibleBoxEdges(const BoxParams& p, const Eigen::Vector3d& center) {
  const double c = std::cos(p[2]), s = std::sin(p[2]);
  const Eigen::Vector3d ex(c, s, 0), ey(-s, c, 0), ez(0, 0, 1), mid(p[0], p[1], p[5] / 2);
  const Eigen::Vector3d normal[6] = {-ey, ex, ey, -ex, ez, -ez};
  const double half[6] = {p[4] / 2, p[3] / 2, p[4] / 2, p[3] / 2, p[5] / 2, p[5] / 2};
  bool visible[6];
  for (int f = 0; f < 6; ++f) visible[f] = (center - (mid + half[f] * normal[f])).dot(normal[f]) > 0;
  std::vector<int> edges;
  for (int e = 0; e < 12; ++e)
    if (visible[kEdgeFaces[e][0]] || visible[kEdgeFaces[e][1]]) edges.push_back(e);
  return edges;
}

EdgeImage EdgeImage::From(const cv::Mat& img, double smooth_sigma_px) {
  cv::Mat grey;
  if (img.channels() == 3) cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
  else grey = img;
  cv::Mat f;
  grey.convertTo(f, CV_32F);
  if (smooth_sigma_px > 0) cv::GaussianBlur(f, f, cv::Size(0, 0), smooth_sigma_px, smooth_sigma_px, cv::BORDER_REPLICATE);
  EdgeImage e;
  // Central differences (Scharr-weighted across): grey levels per pixel.
  cv::Scharr(f, e.gx, CV_32F, 1, 0, 1.0 / 32.0, 0, cv::BORDER_REPLICATE);
  cv::Scharr(f, e.gy, CV_32F, 0, 1, 1.0 / 32.0, 0, cv::BORDER_REPLICATE);
  return e;
}

nlohmann::json EdgeSearchResult::Figures() const {
  return {{"samples", samples}, {"targets", targets.size()}, {"edges_used", edges_used}};
}

namespace {

float Bilinear(const cv::Mat& m, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= m.cols || y0 + 1 >= m.rows) return 0.0f;
  const float ax = static_cast<float>(x - x0), ay = static_cast<float>(y - y0);
  const float* r0 = m.ptr<float>(y0);
  const float* r1 = m.ptr<float>(y0 + 1);
  return (1 - ay) * ((1 - ax) * r0[x0] + ax * r0[x0 + 1]) + ay * ((1 - ax) * r1[x0] + ax * r1[x0 + 1]);
}

}  // namespace

double DirectionalDerivative(const EdgeImage& im, const Eigen::Vector2d& q, const Eigen::Vector2d& n) {
  return Bilinear(im.gx, q.x(), q.y()) * n.x() + Bilinear(im.gy, q.x(), q.y()) * n.y();
}

namespace {

struct Probe {
  double t = 0;        // offset of the edge along the normal (px)
  double g = 0;        // directional derivative there (signed)
  bool found = false;
};

// The strongest local extremum of the directional derivative of sign `sign` (0: either)
// along the normal, refined by a parabola.
Probe Search(const EdgeImage& im, const Eigen::Vector2d& s, const Eigen::Vector2d& n, double range, int sign) {
  const double step = 0.5;
  const int m = static_cast<int>(std::ceil(range / step));
  std::vector<double> g(2 * m + 1);
  for (int k = -m; k <= m; ++k) {
    const Eigen::Vector2d q = s + (k * step) * n;
    g[k + m] = DirectionalDerivative(im, q, n);
  }
  Probe best;
  double best_abs = 0;
  for (int k = 1; k + 1 < static_cast<int>(g.size()); ++k) {
    const double a = std::abs(g[k]);
    if (sign > 0 && g[k] <= 0) continue;
    if (sign < 0 && g[k] >= 0) continue;
    if (a < std::abs(g[k - 1]) || a < std::abs(g[k + 1]) || a <= best_abs) continue;
    best_abs = a;
    const double l = std::abs(g[k - 1]), r = std::abs(g[k + 1]), den = l - 2 * a + r;
    const double off = den < 0 ? std::clamp(0.5 * (l - r) / den, -0.5, 0.5) : 0.0;
    best.t = (k - m + off) * step;
    best.g = g[k];
    best.found = true;
  }
  return best;
}

}  // namespace

EdgeSearchResult FindEdgeTargets(const BoxParams& p, const std::array<BoxView, 2>& views,
                                 const std::array<const EdgeImage*, 2>& images, const EdgeSearchOptions& o) {
  o.Check();
  EdgeSearchResult res;
  const auto corners = BoxCorners(p);
  for (int view = 0; view < 2; ++view) {
    if (!images[view]) continue;
    const BoxView& cam = views[view];
    for (int e : VisibleBoxEdges(p, cam.center)) {
      Eigen::Vector2d a, b;
      if (!cam.Project(corners[kBoxEdges[e][0]], &a) || !cam.Project(corners[kBoxEdges[e][1]], &b)) continue;
      const Eigen::Vector2d ab = b - a;
      const double len = ab.norm();
      const double usable = len * (1 - 2 * o.end_margin_frac);
      const int count = static_cast<int>(std::floor(usable / o.sample_spacing_px)) + 1;
      if (len < 1e-6 || count < o.min_samples_per_edge) continue;
      const Eigen::Vector2d t = ab / len, n(-t.y(), t.x());
      std::vector<Eigen::Vector2d> pts;
      std::vector<Probe> probes;
      for (int k = 0; k < count; ++k) {
        const double f = o.end_margin_frac + (count > 1 ? (1 - 2 * o.end_margin_frac) * k / (count - 1) : 0.5);
        const Eigen::Vector2d s = a + f * ab;
        if (s.x() < o.search_px + 2 || s.y() < o.search_px + 2 || s.x() > cam.width - o.search_px - 3 ||
            s.y() > cam.height - o.search_px - 3)
          continue;
        pts.push_back(s);
        probes.push_back(Search(*images[view], s, n, o.search_px, 0));
      }
      res.samples += static_cast<int>(pts.size());
      // The polarity most samples agree on (a box face is darker or brighter than what
      // lies beyond it along the whole edge), then each sample's edge of that polarity.
      int pos = 0, neg = 0;
      for (const Probe& q : probes)
        if (q.found) (q.g > 0 ? pos : neg) += 1;
      if (pos + neg < o.min_samples_per_edge) continue;
      const int sign = pos >= neg ? 1 : -1;
      std::vector<Probe> chosen(pts.size());
      std::vector<double> strengths;
      for (size_t k = 0; k < pts.size(); ++k) {
        chosen[k] = Search(*images[view], pts[k], n, o.search_px, sign);
        if (chosen[k].found) strengths.push_back(std::abs(chosen[k].g));
      }
      if (static_cast<int>(strengths.size()) < o.min_samples_per_edge) continue;
      const double floor_strength = std::max(o.min_strength, o.min_relative_strength * Median(strengths));
      int used = 0;
      for (size_t k = 0; k < pts.size(); ++k) {
        if (!chosen[k].found || std::abs(chosen[k].g) < floor_strength) continue;
        EdgeTarget tgt;
        tgt.edge = e;
        tgt.view = view;
        tgt.px = pts[k] + chosen[k].t * n;
        tgt.strength = std::abs(chosen[k].g);
        res.targets.push_back(tgt);
        ++used;
      }
      if (used >= o.min_samples_per_edge) ++res.edges_used;
      else res.targets.resize(res.targets.size() - used);
    }
  }
  return res;
}

}  // namespace stepover::pipeline
