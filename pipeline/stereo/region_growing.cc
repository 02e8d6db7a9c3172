#include "pipeline/stereo/region_growing.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <queue>
#include <vector>

#include <opencv2/imgproc.hpp>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/error.h"
#include "core/stage_timer.h"
#include "core/stats.h"
#include "pipeline/stereo/subpixel.h"
#include "pipeline/stereo/zncc.h"

namespace stepover::pipeline {

void RegionGrowingOptions::Check() const {
  STEPOVER_CHECK_GE(window_radius, 1);
  STEPOVER_CHECK_LE(window_radius, 15);
  STEPOVER_CHECK_GT(min_zncc, -1);
  STEPOVER_CHECK_LT(min_zncc, 1);
  STEPOVER_CHECK_GT(min_seed_zncc, -1);
  STEPOVER_CHECK_LT(min_seed_zncc, 1);
  STEPOVER_CHECK_GE(max_disparity_step, 0);
  STEPOVER_CHECK_GE(min_texture, 0);
  STEPOVER_CHECK_GE(max_disparity, min_disparity);
  STEPOVER_CHECK_GE(outlier_radius, 0);
  STEPOVER_CHECK_GT(outlier_threshold, 0);
  STEPOVER_CHECK_GE(subpixel_steps, 0);
  STEPOVER_CHECK_LE(subpixel_steps, 64);
}

nlohmann::json RegionGrowingResult::Figures() const {
  return {{"seeds", seeds_given},
          {"seeds_used", seeds_used},
          {"dense_points", matched},
          {"mask_area", mask_area},
          {"coverage", mask_area > 0 ? static_cast<double>(matched) / mask_area : 0.0},
          {"outliers_dropped", outliers_dropped},
          {"zncc_evaluations", zncc_evaluations}};
}

namespace {

// The matching image as CV_32F grey: a CV_32F grey input as it is (shared, not copied).
cv::Mat GreyF(const cv::Mat& img) {
  if (img.type() == CV_32FC1) return img;
  cv::Mat g = img;
  if (img.channels() == 3) cv::cvtColor(img, g, cv::COLOR_BGR2GRAY);
  else if (img.channels() == 4) cv::cvtColor(img, g, cv::COLOR_BGRA2GRAY);
  cv::Mat f;
  g.convertTo(f, CV_32F);
  return f;
}

struct Candidate {
  float score;
  int x, y, d;
  bool operator<(const Candidate& o) const { return score < o.score; }
};

class Matcher {
 public:
  // Matches are asked for at left pixels in `region` and disparities in [d_lo, d_hi] (and
  // one beyond either end, for the sub-pixel step): the window statistics are taken over
  // those pixels of each image only.
  Matcher(const cv::Mat& left, const cv::Mat& right, const RegionGrowingOptions& o, const cv::Rect& region, double d_lo,
          double d_hi)
      : L_(GreyF(left)), R_(GreyF(right)), o_(o), r_(o.window_radius) {
    const int W = L_.cols;
    const int lo = static_cast<int>(std::floor(std::clamp(d_lo, -1.0 * W, 1.0 * W))) - 1;
    const int hi = static_cast<int>(std::ceil(std::clamp(d_hi, -1.0 * W, 1.0 * W))) + 1;
    sl_ = ComputeWindowStats(L_, r_, region);
    sr_ = ComputeWindowStats(R_, r_, cv::Rect(region.x - hi, region.y, region.width + hi - lo, region.height));
  }
  bool Inside(int x, int y, int d) const {
    const int xr = x - d;
    return y - r_ >= 0 && y + r_ < L_.rows && x - r_ >= 0 && x + r_ < L_.cols && xr - r_ >= 0 && xr + r_ < R_.cols;
  }
  bool Textured(int x, int y, int d) const {
    return sl_.Sigma(x, y) >= o_.min_texture && sr_.Sigma(x - d, y) >= o_.min_texture;
  }
  // ZNCC of the left window at (x, y) and the right one at (x - d, y), from the window
  // statistics (zncc.h); -2 when undefined (outside, or a flat window).
  float Zncc(int x, int y, int d) {
    if (!Inside(x, y, d)) return -2.0f;
    if (sl_.Inv(x, y) == 0.0f || sr_.Inv(x - d, y) == 0.0f) return -2.0f;
    ++evaluations;
    return ZnccWithStats(L_, R_, sl_, sr_, x, x - d, y, -2.0f);
  }
  long long evaluations = 0;
  // Zncc(x, y, d) is a correlation (not -2) at d, and its statistics are at hand.
  bool Defined(int x, int y, int d) const {
    return Inside(x, y, d) && sr_.Covers(x - d, y) && sl_.Inv(x, y) != 0.0f && sr_.Inv(x - d, y) != 0.0f;
  }
  // Zncc(x, y, d) for d = d0 .. d0 + 3, all Defined; the caller counts the evaluations
  // it uses (Count).
  void Zncc4(int x, int y, int d0, float* out) const { ZnccWithStats4(L_, R_, sl_, sr_, x, x - d0, y, out); }
  void Count(int n) { evaluations += n; }
  // Zncc(x, y, d) for d = d0 .. d1, into out[d - d0]: four disparities at a time where all
  // four are defined (ZnccWithStats4, the same values).
  void ZnccRange(int x, int y, int d0, int d1, float* out) {
    for (int d = d0; d <= d1;) {
      if (d + 3 <= d1 && Defined(x, y, d) && Defined(x, y, d + 1) && Defined(x, y, d + 2) && Defined(x, y, d + 3)) {
        ZnccWithStats4(L_, R_, sl_, sr_, x, x - d, y, out + (d - d0));
        evaluations += 4;
        d += 4;
      } else {
        out[d - d0] = Zncc(x, y, d);
        ++d;
      }
    }
  }

  // ZNCC against the right image linearly interpolated at x - dd[k] (dd real), for the n
  // disparities dd; -2 where undefined.
  void ZnccInterp(int x, int y, const double* dd, int n, float* out) {
    constexpr int kBatch = 32;
    int x0[kBatch], idx[kBatch];
    float a[kBatch];
    double z[kBatch];
    const bool rows_in = y - r_ >= 0 && y + r_ < L_.rows && x - r_ >= 0 && x + r_ < L_.cols;
    for (int k0 = 0; k0 < n; k0 += kBatch) {
      int m = 0;
      for (int k = k0; k < std::min(n, k0 + kBatch); ++k) {
        out[k] = -2.0f;
        const double xr = x - dd[k];
        const int x0k = static_cast<int>(std::floor(xr));
        if (!rows_in || x0k - r_ < 0 || x0k + r_ + 1 >= R_.cols) continue;
        x0[m] = x0k;
        a[m] = static_cast<float>(xr - x0k);
        idx[m++] = k;
      }
      evaluations += m;
      ZnccInterpolatedMany(L_, R_, x, x0, a, m, y, r_, -2.0, z);
      for (int j = 0; j < m; ++j) out[idx[j]] = static_cast<float>(z[j]);
    }
  }

 private:
  cv::Mat L_, R_;
  WindowStats sl_, sr_;
  const RegionGrowingOptions& o_;
  int r_;
};

// The ZNCC of (x, y, d) as Matcher::Zncc gives it, remembered: growing asks for the same
// scores again and again (a pixel is tried from each accepted neighbour, at the same few
// disparities, and the sub-pixel step asks for d - 1, d, d + 1 once more). Four slots per
// pixel of `region`, direct-mapped by d mod 4, so the four consecutive disparities around
// a pixel's never evict each other; elsewhere the matcher is asked directly.
class ZnccCache {
 public:
  ZnccCache(Matcher* m, const cv::Rect& region)
      : m_(m), region_(region), slots_(static_cast<size_t>(region.area()) * 4, Slot{kEmpty, 0.0f}) {}
  float Zncc(int x, int y, int d) {
    if (!region_.contains(cv::Point(x, y)) || d == kEmpty) return m_->Zncc(x, y, d);
    Slot& s = slots_[(static_cast<size_t>(y - region_.y) * region_.width + (x - region_.x)) * 4 + (d & 3)];
    if (s.d != d) s = Slot{d, m_->Zncc(x, y, d)};
    return s.z;
  }
  // Zncc(x, y, d0 + k) into out[k] for each k < n with want[k] (the same values, and the
  // same evaluations counted): where two or more are not remembered, n <= 4, and four
  // consecutive disparities around them are all defined, those four in one pass (the
  // extra ones neither kept nor counted).
  void Many(int x, int y, int d0, int n, const bool* want, float* out) {
    if (n > 4 || !region_.contains(cv::Point(x, y))) {
      for (int k = 0; k < n; ++k)
        if (want[k]) out[k] = Zncc(x, y, d0 + k);
      return;
    }
    Slot* base = &slots_[(static_cast<size_t>(y - region_.y) * region_.width + (x - region_.x)) * 4];
    int missing[4], nm = 0;
    for (int k = 0; k < n; ++k) {
      if (!want[k]) continue;
      const int d = d0 + k;
      if (base[d & 3].d == d) out[k] = base[d & 3].z;
      else missing[nm++] = k;
    }
    if (nm >= 2) {
      const int first = d0 + missing[0], last = d0 + missing[nm - 1];
      for (int b = first; b >= last - 3; --b) {
        if (!(m_->Defined(x, y, b) && m_->Defined(x, y, b + 1) && m_->Defined(x, y, b + 2) && m_->Defined(x, y, b + 3)))
          continue;
        float z4[4];
        m_->Zncc4(x, y, b, z4);
        m_->Count(nm);
        for (int j = 0; j < nm; ++j) {
          const int d = d0 + missing[j];
          base[d & 3] = Slot{d, z4[d - b]};
          out[missing[j]] = z4[d - b];
        }
        return;
      }
    }
    for (int j = 0; j < nm; ++j) {
      const int d = d0 + missing[j];
      base[d & 3] = Slot{d, m_->Zncc(x, y, d)};
      out[missing[j]] = base[d & 3].z;
    }
  }

 private:
  static constexpr int kEmpty = std::numeric_limits<int>::min();
  struct Slot {
    int d;
    float z;
  };
  Matcher* m_;
  cv::Rect region_;
  std::vector<Slot> slots_;
};

// The median filter's counts over columns x0..x1 and rows y0..y1 of `disp` around a
// disparity d: finite values n, those with d - v > t (below) and v - d > t (above), with
// t_up the first float above t; four columns to the SSE2 lanes. False (nothing counted)
// where the lanes would read past the row, or without SSE2.
bool CountAround(const cv::Mat& disp, float d, float t_up, int x0, int x1, int y0, int y1, int* n, int* below,
                 int* above) {
#if defined(__SSE2__)
  const int len = x1 - x0 + 1, chunks = (len + 3) / 4;
  if (len <= 0 || x0 + 4 * chunks > disp.cols) return false;
  static const int kBits[16] = {0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4};
  const __m128 dv = _mm_set1_ps(d), tv = _mm_set1_ps(t_up), inf = _mm_set1_ps(std::numeric_limits<float>::infinity());
  const __m128 abs_mask = _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff));
  const __m128 sign = _mm_castsi128_ps(_mm_set1_epi32(static_cast<int>(0x80000000u)));
  const int rem = len - 4 * (chunks - 1);  // lanes of the last chunk, 1..4
  const __m128 last = _mm_castsi128_ps(_mm_setr_epi32(-1, rem > 1 ? -1 : 0, rem > 2 ? -1 : 0, rem > 3 ? -1 : 0));
  int cn = 0, cb = 0, ca = 0;
  for (int yy = y0; yy <= y1; ++yy) {
    const float* row = disp.ptr<float>(yy) + x0;
    for (int c = 0; c < chunks; ++c) {
      const __m128 v = _mm_loadu_ps(row + 4 * c);
      __m128 fin = _mm_cmplt_ps(_mm_and_ps(v, abs_mask), inf);
      if (c == chunks - 1) fin = _mm_and_ps(fin, last);
      const __m128 e = _mm_sub_ps(dv, v);
      cn += kBits[_mm_movemask_ps(fin)];
      cb += kBits[_mm_movemask_ps(_mm_and_ps(fin, _mm_cmpge_ps(e, tv)))];
      ca += kBits[_mm_movemask_ps(_mm_and_ps(fin, _mm_cmpge_ps(_mm_xor_ps(e, sign), tv)))];
    }
  }
  *n += cn, *below += cb, *above += ca;
  return true;
#else
  (void)disp, (void)d, (void)t_up, (void)x0, (void)x1, (void)y0, (void)y1, (void)n, (void)below, (void)above;
  return false;
#endif
}

}  // namespace

void GridSeedOptions::Check() const {
  STEPOVER_CHECK(step >= 1 && window_radius >= 1 && mask_margin >= 0);
  STEPOVER_CHECK(min_zncc > -1 && min_zncc < 1 && max_second_ratio > 0 && max_second_ratio <= 1);
}

std::vector<DenseSeed> GridSeeds(const cv::Mat& left, const cv::Mat& right, const cv::Mat& mask,
                                 const std::function<double(int, int)>& min_disparity, double max_disparity,
                                 const GridSeedOptions& g) {
  g.Check();
  RegionGrowingOptions ro;
  ro.window_radius = g.window_radius;
  cv::Mat inner = mask;
  if (!mask.empty() && g.mask_margin > 0)
    cv::erode(mask, inner, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * g.mask_margin + 1, 2 * g.mask_margin + 1)));
  // Grid points lie in the inner mask, at disparities from 0 (min_disparity is clamped
  // there) to max_disparity.
  Matcher m(left, right, ro, inner.empty() ? cv::Rect(0, 0, left.cols, left.rows) : cv::boundingRect(inner), 0.0,
            std::ceil(max_disparity));
  std::vector<DenseSeed> seeds;
  std::vector<float> z;
  for (int y = g.window_radius; y < left.rows - g.window_radius; y += g.step)
    for (int x = g.window_radius; x < left.cols - g.window_radius; x += g.step) {
      if (!inner.empty() && !inner.at<uchar>(y, x)) continue;
      const int d0 = std::max(0, static_cast<int>(std::floor(min_disparity(x, y))));
      const int d1 = static_cast<int>(std::ceil(max_disparity));
      if (d1 - d0 < 2) continue;
      z.assign(d1 - d0 + 1, -2.0f);
      m.ZnccRange(x, y, d0, d1, z.data());
      int best = -1;
      for (int d = d0; d <= d1; ++d)
        if (best < 0 || z[d - d0] > z[best]) best = d - d0;
      if (best <= 0 || best >= static_cast<int>(z.size()) - 1 || z[best] < g.min_zncc) continue;
      float second = -1.0f;
      for (int k = 0; k < static_cast<int>(z.size()); ++k)
        if (std::abs(k - best) > 1) second = std::max(second, z[k]);
      if (second > g.max_second_ratio * z[best]) continue;
      const float off = static_cast<float>(ParabolaPeakOffset(z[best - 1], z[best], z[best + 1], 1e-6f).value_or(0.0));
      seeds.push_back(DenseSeed{cv::Point2f(static_cast<float>(x), static_cast<float>(y)), d0 + best + off});
    }
  return seeds;
}

RegionGrowingResult GrowRegions(const cv::Mat& left, const cv::Mat& right, const cv::Mat& mask,
                                const std::vector<DenseSeed>& seeds, const RegionGrowingOptions& o) {
  o.Check();
  STEPOVER_CHECK(left.size() == right.size());
  STEPOVER_CHECK(mask.empty() || (mask.type() == CV_8U && mask.size() == left.size()));
  StageTimer timer;
  const int W = left.cols, H = left.rows;
  RegionGrowingResult out;
  out.seeds_given = static_cast<int>(seeds.size());
  out.mask_area = mask.empty() ? W * H : cv::countNonZero(mask);
  // Every pixel asked for is in the mask.
  const cv::Rect region = mask.empty() ? cv::Rect(0, 0, W, H) : cv::boundingRect(mask);
  Matcher matcher(left, right, o, region, o.min_disparity, o.max_disparity);
  ZnccCache m(&matcher, region);
  // The integer disparities, over `region` (every pixel matched is in the mask).
  cv::Mat disp_region(region.size(), CV_32S, cv::Scalar(std::numeric_limits<int>::min()));
  auto disp_int = [&](int x, int y) -> int& { return disp_region.at<int>(y - region.y, x - region.x); };
  cv::Mat right_taken = cv::Mat::zeros(H, W, CV_8U);
  auto in_mask = [&](int x, int y) { return mask.empty() || mask.at<uchar>(y, x) != 0; };
  auto d_ok = [&](int d) { return d >= o.min_disparity && d <= o.max_disparity; };

  std::priority_queue<Candidate> queue;
  // Seeds: the best integer disparity within +/- 1 of the sparse match's.
  for (const auto& s : seeds) {
    const int x = static_cast<int>(std::lround(s.left.x)), y = static_cast<int>(std::lround(s.left.y));
    if (x < 0 || y < 0 || x >= W || y >= H || !in_mask(x, y)) continue;
    const int d0 = static_cast<int>(std::lround(s.disparity));
    Candidate best{-2.0f, x, y, d0};
    for (int d = d0 - 1; d <= d0 + 1; ++d) {
      if (!d_ok(d) || !matcher.Inside(x, y, d) || !matcher.Textured(x, y, d)) continue;
      const float z = m.Zncc(x, y, d);
      if (z > best.score) best = Candidate{z, x, y, d};
    }
    if (best.score >= o.min_seed_zncc) {
      queue.push(best);
      ++out.seeds_used;
    }
  }

  static const int kN4[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
  static const int kN8[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {-1, -1}, {1, -1}, {-1, 1}};
  const int nn = o.eight_connected ? 8 : 4;
  const int (*nbr)[2] = o.eight_connected ? kN8 : kN4;

  const int n_step = 2 * o.max_disparity_step + 1;
  const std::unique_ptr<bool[]> want(new bool[n_step]);
  std::vector<float> z_step(n_step);
  // Best-first propagation: the most reliable match is always accepted first.
  while (!queue.empty()) {
    const Candidate c = queue.top();
    queue.pop();
    int& dl = disp_int(c.x, c.y);
    if (dl != std::numeric_limits<int>::min()) continue;
    if (o.uniqueness && right_taken.at<uchar>(c.y, c.x - c.d)) continue;
    dl = c.d;
    right_taken.at<uchar>(c.y, c.x - c.d) = 1;
    for (int k = 0; k < nn; ++k) {
      const int x = c.x + nbr[k][0], y = c.y + nbr[k][1];
      if (x < 0 || y < 0 || x >= W || y >= H || !in_mask(x, y)) continue;
      if (disp_int(x, y) != std::numeric_limits<int>::min()) continue;
      Candidate best{-2.0f, x, y, 0};
      const int d0 = c.d - o.max_disparity_step;
      for (int k = 0; k < n_step; ++k) {
        const int d = d0 + k;
        want[k] = d_ok(d) && matcher.Inside(x, y, d) && matcher.Textured(x, y, d) &&
                  !(o.uniqueness && right_taken.at<uchar>(y, x - d));
      }
      m.Many(x, y, d0, n_step, want.get(), z_step.data());
      for (int k = 0; k < n_step; ++k)
        if (want[k] && z_step[k] > best.score) best = Candidate{z_step[k], x, y, d0 + k};
      if (best.score >= o.min_zncc) queue.push(best);
    }
  }

  // Sub-pixel refinement (and the peak test) on the accepted integer disparities.
  out.disparity.create(H, W, CV_32F);
  out.disparity.setTo(std::numeric_limits<float>::infinity());
  out.score = cv::Mat::zeros(H, W, CV_32F);
  const int K = o.subpixel_steps;
  std::vector<double> fine_d(2 * K + 1);
  std::vector<float> z(2 * K + 1);
  for (int y = region.y; y < region.y + region.height; ++y)
    for (int x = region.x; x < region.x + region.width; ++x) {
      const int d = disp_int(x, y);
      if (d == std::numeric_limits<int>::min()) continue;
      const float c0 = m.Zncc(x, y, d);
      const float cm = m.Zncc(x, y, d - 1), cp = m.Zncc(x, y, d + 1);
      const bool have_both = cm > -2.0f && cp > -2.0f;
      if (o.require_peak && have_both && (cm > c0 || cp > c0)) continue;
      float dd = static_cast<float>(d);
      if (o.subpixel && have_both) {
        if (const auto off = ParabolaPeakOffset(cm, c0, cp, 1e-6f)) dd += static_cast<float>(*off);
        if (K > 0) {
          // Fine search on the interpolated right image around the parabola's estimate.
          const double step = 1.0 / K;
          for (int k = -K; k <= K; ++k) fine_d[k + K] = dd + k * step * 0.5;
          matcher.ZnccInterp(x, y, fine_d.data(), 2 * K + 1, z.data());
          int best = -1;
          for (int k = -K; k <= K; ++k)
            if (best < 0 || z[k + K] > z[best]) best = k + K;
          if (best > 0 && best < 2 * K && z[best - 1] > -2.0f && z[best + 1] > -2.0f) {
            const double off = ParabolaPeakOffset(z[best - 1], z[best], z[best + 1], 1e-9f).value_or(0.0);
            dd = static_cast<float>(dd + (best - K + off) * step * 0.5);
          } else if (best >= 0 && z[best] > -2.0f) {
            dd = static_cast<float>(dd + (best - K) * step * 0.5);
          }
        }
      }
      out.disparity.at<float>(y, x) = dd;
      out.score.at<float>(y, x) = c0;
      ++out.matched;
    }
  // Median outlier filter: wrong patches of a few pixels and window-straddling edges. A
  // pixel goes when |d - m| > t for m the upper median (sorted[n / 2]) of its (2 r + 1)^2
  // neighbourhood's disparities, decided by counting (BeyondUpperMedian).
  if (o.outlier_radius > 0) {
    const int r = o.outlier_radius;
    const double t = o.outlier_threshold;
    std::vector<cv::Point> drop;  // applied after the pass, which reads the disparities before it
    // e > t for a float e is e >= t_up, the first float above t.
    float t_up = static_cast<float>(t);
    while (double{t_up} <= t) t_up = std::nextafter(t_up, std::numeric_limits<float>::infinity());
    while (double{std::nextafter(t_up, -std::numeric_limits<float>::infinity())} > t)
      t_up = std::nextafter(t_up, -std::numeric_limits<float>::infinity());
    // Disparities exist in `region` only: the loops (and the neighbourhoods) stay in it.
    const int rx0 = region.x, rx1 = region.x + region.width - 1;
    const int ry0 = region.y, ry1 = region.y + region.height - 1;
    for (int y = ry0; y <= ry1; ++y)
      for (int x = rx0; x <= rx1; ++x) {
        const float d = out.disparity.at<float>(y, x);
        if (!std::isfinite(d)) continue;
        int n = 0, below = 0, above = 0;
        const int x0 = std::max(rx0, x - r), x1 = std::min(rx1, x + r);
        const int y0 = std::max(ry0, y - r), y1 = std::min(ry1, y + r);
        if (!CountAround(out.disparity, d, t_up, x0, x1, y0, y1, &n, &below, &above)) {
          for (int yy = y0; yy <= y1; ++yy) {
            const float* row = out.disparity.ptr<float>(yy);
            for (int xx = x0; xx <= x1; ++xx) {
              const float v = row[xx];
              const bool finite = std::abs(v) < std::numeric_limits<float>::infinity();
              const float e = d - v;
              n += finite;
              below += finite & (e > t);
              above += finite & (-e > t);
            }
          }
        }
        if (BeyondUpperMedian(n, below, above)) {
          drop.emplace_back(x, y);
          out.score.at<float>(y, x) = 0;
          ++out.outliers_dropped;
          --out.matched;
        }
      }
    for (const cv::Point& p : drop) out.disparity.at<float>(p) = std::numeric_limits<float>::infinity();
  }
  out.zncc_evaluations = matcher.evaluations;
  out.ms = timer.ms();
  return out;
}

}  // namespace stepover::pipeline
