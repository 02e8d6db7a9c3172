#include "pipeline/robust/collapsed_depth.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"
#include "core/stats.h"

namespace stepover::pipeline {

void CollapsedDepthOptions::Check() const {
  STEPOVER_CHECK_GT(max_extent, 0.0);
  STEPOVER_CHECK_GT(step, 0.0);
  STEPOVER_CHECK_GE(min_separation_px, 0.0);
  STEPOVER_CHECK_GT(sample_spacing_px, 0.0);
  STEPOVER_CHECK_GE(end_margin_frac, 0.0);
  STEPOVER_CHECK_LT(end_margin_frac, 0.5);
  STEPOVER_CHECK_GE(min_samples, 1);
  STEPOVER_CHECK_GE(min_strength, 0.0);
  STEPOVER_CHECK_GE(min_contrast, 0.0);
  STEPOVER_CHECK_GT(ambiguity, 0.0);
  STEPOVER_CHECK_GE(max_floor_fraction, 0.0);
  STEPOVER_CHECK_GE(min_side_ratio, 0.0);
}

nlohmann::json CollapsedDepthResult::Figures() const {
  nlohmann::json f = {{"applied", applied}, {"axis", axis}, {"before", before}, {"candidates", candidates}};
  if (!applied) f["reason"] = reason;
  if (candidates > 0) {
    f["extent"] = extent;
    f["sigma"] = sigma;
    f["score"] = score;
    f["median_score"] = median_score;
    f["rival"] = rival;
    f["rival_score"] = rival_score;
    f["floor_fraction"] = floor_fraction;
    f["side_scores"] = side_scores;
    f["verified"] = verified;
  }
  return f;
}

namespace {

// The grey-level steps across the segment a-b (floor frame) in one view: their signed
// sum, and how many samples it took (0: not seen).
std::pair<double, int> StepSum(const BoxView& view, const EdgeImage& image, const Eigen::Vector3d& a3,
                                const Eigen::Vector3d& b3, const CollapsedDepthOptions& o) {
  Eigen::Vector2d a, b;
  if (!view.Project(a3, &a) || !view.Project(b3, &b)) return {0.0, 0};
  const Eigen::Vector2d ab = b - a;
  const double len = ab.norm();
  if (len < 1e-6) return {0.0, 0};
  const Eigen::Vector2d n(-ab.y() / len, ab.x() / len);
  const int count = static_cast<int>(std::floor(len * (1 - 2 * o.end_margin_frac) / o.sample_spacing_px)) + 1;
  double sum = 0;
  int used = 0;
  for (int k = 0; k < count; ++k) {
    const double f = o.end_margin_frac + (count > 1 ? (1 - 2 * o.end_margin_frac) * k / (count - 1) : 0.5);
    const Eigen::Vector2d s = a + f * ab;
    if (s.x() < 2 || s.y() < 2 || s.x() > view.width - 3 || s.y() > view.height - 3) continue;
    sum += DirectionalDerivative(image, s, n);
    ++used;
  }
  return {sum, used};
}

// The same summed over both views: the signed sum and the samples.
std::pair<double, int> BothViews(const std::array<BoxView, 2>& views, const std::array<const EdgeImage*, 2>& images,
                                 const Eigen::Vector3d& a, const Eigen::Vector3d& b, const CollapsedDepthOptions& o) {
  double sum = 0;
  int used = 0;
  for (int v = 0; v < 2; ++v) {
    if (!images[v]) continue;
    const auto [vs, vn] = StepSum(views[v], *images[v], a, b, o);
    sum += vs, used += vn;
  }
  return {sum, used};
}

}  // namespace

CollapsedDepthResult ExtendCollapsedBox(const Box& box, double collapsed_extent, const std::array<BoxView, 2>& views,
                                        const std::array<const EdgeImage*, 2>& images, const cv::Mat& floor_seen,
                                        const CollapsedDepthOptions& o) {
  o.Check();
  CollapsedDepthResult r;
  r.box = box;
  if (!(box.size_y < collapsed_extent)) {
    r.reason = "not collapsed";
    return r;
  }
  r.axis = 1;
  r.before = box.size_y;
  if (box.size_x < collapsed_extent) {
    r.reason = "both extents collapsed (an edge, not a face)";
    return r;
  }
  if (!images[0] && !images[1]) {
    r.reason = "no images";
    return r;
  }
  const double yaw = Deg2Rad(box.yaw_deg);
  const Eigen::Vector3d ux(std::cos(yaw), std::sin(yaw), 0), uy(-std::sin(yaw), std::cos(yaw), 0);
  const Eigen::Vector3d centre(box.cx, box.cy, 0), up(0, 0, box.size_z);
  const Eigen::Vector3d& eye = views[0].center;
  if (!(eye.z() > box.size_z)) {
    r.reason = "the top is not seen (the camera is not above it)";
    return r;
  }
  // The face the fit took looks towards the camera; the box lies behind it.
  const double s = (eye - centre).dot(uy) >= 0 ? 1.0 : -1.0;
  const Eigen::Vector3d face = centre + s * (box.size_y / 2) * uy;
  const Eigen::Vector3d half_x = (box.size_x / 2) * ux;
  auto far_edge = [&](double depth, Eigen::Vector3d* a, Eigen::Vector3d* b) {
    const Eigen::Vector3d mid = face - s * depth * uy + up;
    *a = mid - half_x, *b = mid + half_x;
  };
  // Every depth from the face itself (where the far edge is the near one) on; the near
  // top edge's own peak is left out below.
  std::vector<double> depth, score;
  for (double d = 0; d <= o.max_extent + 1e-12; d += o.step) {
    Eigen::Vector3d a, b;
    far_edge(d, &a, &b);
    const auto [sum, used] = BothViews(views, images, a, b, o);
    if (used < o.min_samples) break;  // the far edge leaves the images
    depth.push_back(d);
    score.push_back(std::abs(sum) / used);
  }
  // The near edge's peak: the strongest step within the fitted extent (and the edge's
  // blur beyond it), up to its top and on down to the first local minimum.
  size_t start = 0;
  {
    Eigen::Vector2d near_mid, mid;
    const bool near_seen = views[0].Project(face + up, &near_mid);
    Eigen::Vector3d a, b;
    size_t near = 0;
    for (size_t k = 0; k < depth.size(); ++k) {
      far_edge(depth[k], &a, &b);
      const bool close =
          near_seen && views[0].Project(0.5 * (a + b), &mid) && (mid - near_mid).norm() < o.min_separation_px;
      if (depth[k] > box.size_y && !close) break;
      if (score[k] > score[near]) near = k;
    }
    start = near;
    while (start + 1 < score.size() && score[start + 1] >= score[start]) ++start;  // up to its top
    while (start + 1 < score.size() && score[start + 1] <= score[start]) ++start;  // down its far side
  }
  depth.erase(depth.begin(), depth.begin() + static_cast<long>(start));
  score.erase(score.begin(), score.begin() + static_cast<long>(start));
  r.candidates = static_cast<int>(depth.size());
  if (depth.size() < 3) {
    r.reason = "the far edge leaves the images";
    return r;
  }
  // The left pixels that see the top's plane over the footprint, binned by how far behind
  // the face (one bin per step), and how many of them see the floor.
  const int bins = static_cast<int>(std::ceil(o.max_extent / o.step)) + 2;
  std::vector<int> total(bins, 0), on_floor(bins, 0);
  if (!floor_seen.empty()) {
    const BoxView& v = views[0];
    const Eigen::Matrix3d to_floor = v.Rt.transpose();
    for (int y = 0; y < floor_seen.rows; ++y)
      for (int x = 0; x < floor_seen.cols; ++x) {
        const Eigen::Vector3d dir = to_floor * Eigen::Vector3d((x - v.cx) / v.fx, (y - v.cy) / v.fy, 1.0);
        if (!(dir.z() < -1e-9)) continue;
        const Eigen::Vector3d q = eye + ((box.size_z - eye.z()) / dir.z()) * dir - face;
        const double behind = -s * q.dot(uy), along = q.dot(ux);
        if (behind < 0 || behind >= (bins - 1) * o.step || std::abs(along) > box.size_x / 2) continue;
        const int bin = static_cast<int>(behind / o.step);
        ++total[bin];
        on_floor[bin] += floor_seen.at<uchar>(y, x) == 1;
      }
  }
  std::vector<int> cum_total(bins + 1, 0), cum_floor(bins + 1, 0);
  for (int b = 0; b < bins; ++b) cum_total[b + 1] = cum_total[b] + total[b], cum_floor[b + 1] = cum_floor[b] + on_floor[b];
  auto floor_fraction = [&](double d) {
    const int b1 = std::min(bins, static_cast<int>(d / o.step) + 1), b0 = std::min(b1, static_cast<int>(d / 2 / o.step));
    const int n = cum_total[b1] - cum_total[b0];
    return n > 0 ? double(cum_floor[b1] - cum_floor[b0]) / n : 0.0;
  };
  // A candidate whose top would show the floor is none (the median, the floor's texture
  // level, is taken before).
  r.median_score = Median(score);
  for (size_t k = 0; k < depth.size(); ++k)
    if (floor_fraction(depth[k]) > o.max_floor_fraction) score[k] = 0;
  const size_t best = std::max_element(score.begin(), score.end()) - score.begin();
  r.score = score[best];
  r.extent = depth[best];
  r.floor_fraction = floor_fraction(r.extent);
  // The peak's half width at half its height, as a Gaussian's sigma.
  size_t lo = best, hi = best;
  while (lo > 0 && score[lo - 1] >= 0.5 * r.score) --lo;
  while (hi + 1 < score.size() && score[hi + 1] >= 0.5 * r.score) ++hi;
  r.sigma = std::max(o.step, 0.5 * (depth[hi] - depth[lo]) / 1.1774);
  double& rival_score = r.rival_score;
  for (size_t k = 1; k + 1 < score.size(); ++k) {
    if (k >= lo && k <= hi) continue;
    if (score[k] >= score[k - 1] && score[k] >= score[k + 1] && score[k] > rival_score)
      rival_score = score[k], r.rival = depth[k];
  }
  if (rival_score >= o.ambiguity * r.score) r.sigma = std::max(r.sigma, std::abs(r.rival - r.extent));
  if (r.score < o.min_strength || r.score < o.min_contrast * r.median_score) {
    r.reason = "no clear far edge (" + std::to_string(r.score) + " grey levels / px, median " +
               std::to_string(r.median_score) + ")";
    return r;
  }
  if (best + 1 == score.size()) {
    r.reason = "the strongest edge is at the end of the search";
    return r;
  }
  r.applied = true;
  // The top's side edges at that depth.
  bool sides_seen = true;
  for (int j = 0; j < 2; ++j) {
    const Eigen::Vector3d front = face + up + (j == 0 ? -1.0 : 1.0) * half_x;
    const auto [sum, used] = BothViews(views, images, front, front - s * r.extent * uy, o);
    sides_seen = sides_seen && used >= o.min_samples;
    r.side_scores[j] = used > 0 ? std::abs(sum) / used : 0.0;
  }
  r.verified = sides_seen && std::min(r.side_scores[0], r.side_scores[1]) >= o.min_side_ratio * r.score;
  Box& out = r.box;
  const Eigen::Vector3d c = face - s * (r.extent / 2) * uy;
  out.cx = c.x(), out.cy = c.y();
  out.size_y = r.extent;
  if (out.size_y > out.size_x) {
    std::swap(out.size_x, out.size_y);
    out.yaw_deg += 90.0;
    if (out.yaw_deg > 180.0) out.yaw_deg -= 360.0;
  }
  return r;
}

}  // namespace stepover::pipeline
