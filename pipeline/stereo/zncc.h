#pragma once
// The correlation kernel of every matcher here: the zero-mean normalised
// cross-correlation (ZNCC) of a left and a right window, cov / (sigma_l sigma_r), in
// [-1, 1]. Two evaluations of the same quantity:
// - from the window pair's sums, one pass over the samples in double (ZnccSums, Zncc,
//   ZnccAt, ZnccInterpolatedAt): for windows correlated once (the refinements), or
//   against a sub-pixel shifted image;
// - from per-pixel window statistics precomputed by box filters (WindowStats,
//   ZnccWithStats): for the many evaluations of region growing and grid seeding.
// Where a window is flat the correlation is undefined and the kernel returns the
// caller's `failure` value (the matchers tell "no score" apart by it: -2 lies below
// every real score, -1 at the bottom of their range).
#include <algorithm>
#include <cassert>
#include <cmath>

#include <opencv2/core.hpp>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/image_area.h"

namespace stepover::pipeline {

// Sums of the samples (u left, v right) of a window pair, in double.
struct ZnccSums {
  double l = 0, r = 0, ll = 0, rr = 0, lr = 0;
  void Add(double u, double v) { l += u, r += v, ll += u * u, rr += v * v, lr += u * v; }
};

// ZNCC from the sums of n samples, or `failure` where sqrt(var_l var_r) <= 1e-9 (the
// centred sums of squares; a window that is flat to rounding).
inline double Zncc(const ZnccSums& s, double n, double failure) {
  const double den = std::sqrt(std::max(0.0, s.ll - s.l * s.l / n) * std::max(0.0, s.rr - s.r * s.r / n));
  return den > 1e-9 ? (s.lr - s.l * s.r / n) / den : failure;
}

// ZNCC of the (2 r + 1)^2 windows of two CV_32F images centred on left (x, y) and right
// (xr, y). Both windows must lie inside their images (the caller checks).
inline double ZnccAt(const cv::Mat& left, const cv::Mat& right, int x, int xr, int y, int r, double failure) {
  ZnccSums s;
  for (int dy = -r; dy <= r; ++dy) {
    const float* a = left.ptr<float>(y + dy) + x;
    const float* b = right.ptr<float>(y + dy) + xr;
    for (int dx = -r; dx <= r; ++dx) s.Add(a[dx], b[dx]);
  }
  const int w = 2 * r + 1;
  return Zncc(s, w * w, failure);
}

// The same against the right image linearly interpolated along the row: each right
// sample is (1 - t) R(x0 + dx) + t R(x0 + dx + 1), t in [0, 1) (in float, as the image).
// Columns x0 - r .. x0 + r + 1 must lie inside the right image.
inline double ZnccInterpolatedAt(const cv::Mat& left, const cv::Mat& right, int x, int x0, float t, int y, int r,
                                 double failure) {
  ZnccSums s;
  for (int dy = -r; dy <= r; ++dy) {
    const float* a = left.ptr<float>(y + dy) + x;
    const float* b = right.ptr<float>(y + dy) + x0;
    for (int dx = -r; dx <= r; ++dx) s.Add(a[dx], (1.0f - t) * b[dx] + t * b[dx + 1]);
  }
  const int w = 2 * r + 1;
  return Zncc(s, w * w, failure);
}

namespace zncc_detail {
// The right-hand sums of B positions of ZnccInterpolatedMany at once (B <= 4), in
// registers: rs, rr, lr, as ZnccInterpolatedAt takes them (the same operations in the same
// order per position).
template <int B>
inline void InterpolatedBlock(const cv::Mat& left, const cv::Mat& right, int x, const int* x0, const float* t, int y,
                              int r, double* rs, double* rr, double* lr) {
#if defined(__SSE2__)
  if constexpr (B == 4) {
    // Four positions in the lanes: the interpolation in float, the sums in double pairs.
    const __m128 w0 = _mm_setr_ps(1.0f - t[0], 1.0f - t[1], 1.0f - t[2], 1.0f - t[3]);
    const __m128 w1 = _mm_setr_ps(t[0], t[1], t[2], t[3]);
    __m128d rs01 = _mm_setzero_pd(), rs23 = _mm_setzero_pd(), rr01 = _mm_setzero_pd(), rr23 = _mm_setzero_pd();
    __m128d lr01 = _mm_setzero_pd(), lr23 = _mm_setzero_pd();
    for (int dy = -r; dy <= r; ++dy) {
      const float* a = left.ptr<float>(y + dy) + x;
      const float* row = right.ptr<float>(y + dy);
      const float *b0 = row + x0[0], *b1 = row + x0[1], *b2 = row + x0[2], *b3 = row + x0[3];
      for (int dx = -r; dx <= r; ++dx) {
        const __m128d u = _mm_set1_pd(a[dx]);
        const __m128 p = _mm_setr_ps(b0[dx], b1[dx], b2[dx], b3[dx]);
        const __m128 q = _mm_setr_ps(b0[dx + 1], b1[dx + 1], b2[dx + 1], b3[dx + 1]);
        const __m128 v = _mm_add_ps(_mm_mul_ps(w0, p), _mm_mul_ps(w1, q));
        const __m128d v01 = _mm_cvtps_pd(v), v23 = _mm_cvtps_pd(_mm_movehl_ps(v, v));
        rs01 = _mm_add_pd(rs01, v01), rs23 = _mm_add_pd(rs23, v23);
        rr01 = _mm_add_pd(rr01, _mm_mul_pd(v01, v01)), rr23 = _mm_add_pd(rr23, _mm_mul_pd(v23, v23));
        lr01 = _mm_add_pd(lr01, _mm_mul_pd(u, v01)), lr23 = _mm_add_pd(lr23, _mm_mul_pd(u, v23));
      }
    }
    _mm_storeu_pd(rs, rs01), _mm_storeu_pd(rs + 2, rs23);
    _mm_storeu_pd(rr, rr01), _mm_storeu_pd(rr + 2, rr23);
    _mm_storeu_pd(lr, lr01), _mm_storeu_pd(lr + 2, lr23);
    return;
  }
#endif
  double s[B] = {}, ss[B] = {}, sl[B] = {};
  float w0[B], w1[B];
  for (int k = 0; k < B; ++k) w0[k] = 1.0f - t[k], w1[k] = t[k];
  for (int dy = -r; dy <= r; ++dy) {
    const float* a = left.ptr<float>(y + dy) + x;
    const float* row = right.ptr<float>(y + dy);
    const float* b[B];
    for (int k = 0; k < B; ++k) b[k] = row + x0[k];
    for (int dx = -r; dx <= r; ++dx) {
      const double u = a[dx];
      for (int k = 0; k < B; ++k) {
        const double v = w0[k] * b[k][dx] + w1[k] * b[k][dx + 1];
        s[k] += v, ss[k] += v * v, sl[k] += u * v;
      }
    }
  }
  for (int k = 0; k < B; ++k) rs[k] = s[k], rr[k] = ss[k], lr[k] = sl[k];
}
// The right-hand sums of eight positions whose x0 are X or X + 1 (X their least), in AVX2
// lanes, and with `extra` of a ninth (x0[8], t[8], any column) in the same pass: the same
// operations per position as InterpolatedBlock (AVX2 without FMA, so nothing is
// contracted). False, and nothing computed, where the machine has no AVX2 or the eight
// take other columns (zncc.cc). rs, rr, lr hold 8 (9 with extra) values.
bool InterpolatedBlock8Avx2(const cv::Mat& left, const cv::Mat& right, int x, const int* x0, const float* t, int y,
                            int r, bool extra, double* rs, double* rr, double* lr);
}  // namespace zncc_detail

// The same for n sub-pixel positions of the right window, t[k] in [0, 1) at x0[k] (each
// as ZnccInterpolatedAt takes it): out[k] is ZnccInterpolatedAt(left, right, x, x0[k],
// t[k], y, r, failure), bit for bit (each position's sums are taken in the same order;
// the left window's own, the same for all, once). The positions' sums are independent:
// eight at a time run side by side in AVX2 lanes where they take two neighbouring columns,
// else four in SSE2 lanes.
inline void ZnccInterpolatedMany(const cv::Mat& left, const cv::Mat& right, int x, const int* x0, const float* t,
                                 int n, int y, int r, double failure, double* out) {
  double l = 0, ll = 0;
  for (int dy = -r; dy <= r; ++dy) {
    const float* a = left.ptr<float>(y + dy) + x;
    for (int dx = -r; dx <= r; ++dx) {
      const double u = a[dx];
      l += u, ll += u * u;
    }
  }
  const int w = 2 * r + 1;
  int k = 0;
  // Eight positions at once on an AVX2 machine, where they take two neighbouring columns.
  while (k + 8 <= n) {
    double rs[9], rr[9], lr[9];
    const bool extra = n - k == 9;  // a ninth left over: in the same pass
    if (!zncc_detail::InterpolatedBlock8Avx2(left, right, x, x0 + k, t + k, y, r, extra, rs, rr, lr)) break;
    const int m = extra ? 9 : 8;
    for (int j = 0; j < m; ++j) {
      ZnccSums s;
      s.l = l, s.ll = ll, s.r = rs[j], s.rr = rr[j], s.lr = lr[j];
      out[k + j] = Zncc(s, w * w, failure);
    }
    k += m;
  }
  for (; k < n; k += 4) {
    double rs[4], rr[4], lr[4];
    switch (std::min(4, n - k)) {
      case 4: zncc_detail::InterpolatedBlock<4>(left, right, x, x0 + k, t + k, y, r, rs, rr, lr); break;
      case 3: zncc_detail::InterpolatedBlock<3>(left, right, x, x0 + k, t + k, y, r, rs, rr, lr); break;
      case 2: zncc_detail::InterpolatedBlock<2>(left, right, x, x0 + k, t + k, y, r, rs, rr, lr); break;
      default: zncc_detail::InterpolatedBlock<1>(left, right, x, x0 + k, t + k, y, r, rs, rr, lr); break;
    }
    for (int j = 0; j < std::min(4, n - k); ++j) {
      ZnccSums s;
      s.l = l, s.ll = ll, s.r = rs[j], s.rr = rr[j], s.lr = lr[j];
      out[k + j] = Zncc(s, w * w, failure);
    }
  }
}

// Per-pixel statistics of the (2 r + 1)^2 window around each pixel of a CV_32F image
// (box filters, replicated border): mean, standard deviation, and 1 / (sqrt(n) sigma)
// (0 where sigma <= 1e-6, a flat window), all CV_32F, over the pixels of `rect` only
// (the whole image by default): the matrices are rect's size, pixel (x, y) of the image at
// (x - origin.x, y - origin.y). A pixel's values are those of the whole image's statistics:
// its window's samples are the image's own (the border replicated only at the image's
// edge), and the box filter's running sums give the window's sums exactly wherever those
// are exact in double (always for 8-bit grey levels; the kernels test checks a smoothed
// float image too).
struct WindowStats {
  int radius = 0;
  cv::Point origin;
  cv::Mat mean, sigma, inv;
  float Mean(int x, int y) const { return At(mean, x, y); }
  float Sigma(int x, int y) const { return At(sigma, x, y); }
  float Inv(int x, int y) const { return At(inv, x, y); }
  bool Covers(int x, int y) const {
    return x >= origin.x && y >= origin.y && x < origin.x + mean.cols && y < origin.y + mean.rows;
  }

 private:
  float At(const cv::Mat& m, int x, int y) const {
    assert(Covers(x, y));
    return m.at<float>(y - origin.y, x - origin.x);
  }
};
WindowStats ComputeWindowStats(const cv::Mat& image, int r, cv::Rect rect = kWholeImage);

// ZNCC from the statistics: (sum_k l_k r_k - n mu_l mu_r) inv_l inv_r, the products in
// float, their sum in double; `failure` where either window is flat (inv = 0). The
// windows at left (x, y) and right (xr, y) must lie inside their images, and the
// statistics cover both pixels.
inline float ZnccWithStats(const cv::Mat& left, const cv::Mat& right, const WindowStats& sl, const WindowStats& sr,
                           int x, int xr, int y, float failure) {
  const float il = sl.Inv(x, y), ir = sr.Inv(xr, y);
  if (il == 0.0f || ir == 0.0f) return failure;
  const int r = sl.radius;
  // A sum per row, then theirs (independent additions instead of one chain): a float
  // product has 24 significant bits, and a window's sum of them fits double's 53 exactly
  // unless a product lies more than about 2^-25 below the largest, so the order rarely
  // changes a bit.
  double total = 0;
  for (int dy = -r; dy <= r; ++dy) {
    const float* l = left.ptr<float>(y + dy) + x;
    const float* rr = right.ptr<float>(y + dy) + xr;
    double row = 0;
    for (int dx = -r; dx <= r; ++dx) row += l[dx] * rr[dx];
    total += row;
  }
  const double n = (2 * r + 1) * (2 * r + 1);
  return static_cast<float>((total - n * sl.Mean(x, y) * sr.Mean(xr, y)) * il * ir);
}

// ZnccWithStats at four consecutive disparities at once: out[k] for the right window at
// xr0 - k, k = 0..3, bit for bit ZnccWithStats's (per lane the same float products, the
// same per-row sums in double, in the same order). All four windows must lie inside the
// images, the statistics cover all five pixels, and none of the four is flat.
inline void ZnccWithStats4(const cv::Mat& left, const cv::Mat& right, const WindowStats& sl, const WindowStats& sr,
                           int x, int xr0, int y, float* out) {
  const int r = sl.radius;
#if defined(__SSE2__)
  // Lanes: the right samples at xr0 - 3 + dx .. xr0 + dx, i.e. k = 3, 2, 1, 0.
  __m128d t32 = _mm_setzero_pd(), t10 = _mm_setzero_pd();
  for (int dy = -r; dy <= r; ++dy) {
    const float* l = left.ptr<float>(y + dy) + x;
    const float* rr = right.ptr<float>(y + dy) + xr0 - 3;
    __m128d r32 = _mm_setzero_pd(), r10 = _mm_setzero_pd();
    for (int dx = -r; dx <= r; ++dx) {
      const __m128 p = _mm_mul_ps(_mm_set1_ps(l[dx]), _mm_loadu_ps(rr + dx));
      r32 = _mm_add_pd(r32, _mm_cvtps_pd(p));
      r10 = _mm_add_pd(r10, _mm_cvtps_pd(_mm_movehl_ps(p, p)));
    }
    t32 = _mm_add_pd(t32, r32);
    t10 = _mm_add_pd(t10, r10);
  }
  double lanes[4];  // k = 3, 2, 1, 0
  _mm_storeu_pd(lanes, t32);
  _mm_storeu_pd(lanes + 2, t10);
  const double total[4] = {lanes[3], lanes[2], lanes[1], lanes[0]};
#else
  double total[4] = {0, 0, 0, 0};
  for (int k = 0; k < 4; ++k)
    for (int dy = -r; dy <= r; ++dy) {
      const float* l = left.ptr<float>(y + dy) + x;
      const float* rr = right.ptr<float>(y + dy) + xr0 - k;
      double row = 0;
      for (int dx = -r; dx <= r; ++dx) row += l[dx] * rr[dx];
      total[k] += row;
    }
#endif
  const double n = (2 * r + 1) * (2 * r + 1);
  const float ml = sl.Mean(x, y), il = sl.Inv(x, y);
  for (int k = 0; k < 4; ++k)
    out[k] = static_cast<float>((total[k] - n * ml * sr.Mean(xr0 - k, y)) * il * sr.Inv(xr0 - k, y));
}

}  // namespace stepover::pipeline
