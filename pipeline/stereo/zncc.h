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
// B positions of ZnccInterpolatedMany at once, their sums in registers.
template <int B>
inline void InterpolatedBlock(const cv::Mat& left, const cv::Mat& right, int x, const int* x0, const float* t, int y,
                              int r, double failure, double* out) {
  double l = 0, ll = 0, rs[B] = {}, rr[B] = {}, lr[B] = {};
  float w0[B], w1[B];
  for (int k = 0; k < B; ++k) w0[k] = 1.0f - t[k], w1[k] = t[k];
  for (int dy = -r; dy <= r; ++dy) {
    const float* a = left.ptr<float>(y + dy) + x;
    const float* row = right.ptr<float>(y + dy);
    const float* b[B];
    for (int k = 0; k < B; ++k) b[k] = row + x0[k];
    for (int dx = -r; dx <= r; ++dx) {
      const double u = a[dx];
      l += u, ll += u * u;
      for (int k = 0; k < B; ++k) {
        const double v = w0[k] * b[k][dx] + w1[k] * b[k][dx + 1];
        rs[k] += v, rr[k] += v * v, lr[k] += u * v;
      }
    }
  }
  const int w = 2 * r + 1;
  for (int k = 0; k < B; ++k) {
    ZnccSums s;
    s.l = l, s.ll = ll, s.r = rs[k], s.rr = rr[k], s.lr = lr[k];
    out[k] = Zncc(s, w * w, failure);
  }
}
}  // namespace zncc_detail

// The same for n sub-pixel positions of the right window, t[k] in [0, 1) at x0[k] (each
// as ZnccInterpolatedAt takes it): out[k] is ZnccInterpolatedAt(left, right, x, x0[k],
// t[k], y, r, failure), bit for bit (each position's sums are taken in the same order).
// The positions' sums are independent: four at a time run side by side.
inline void ZnccInterpolatedMany(const cv::Mat& left, const cv::Mat& right, int x, const int* x0, const float* t,
                                 int n, int y, int r, double failure, double* out) {
  int k = 0;
  for (; k + 4 <= n; k += 4) zncc_detail::InterpolatedBlock<4>(left, right, x, x0 + k, t + k, y, r, failure, out + k);
  switch (n - k) {
    case 3: zncc_detail::InterpolatedBlock<3>(left, right, x, x0 + k, t + k, y, r, failure, out + k); break;
    case 2: zncc_detail::InterpolatedBlock<2>(left, right, x, x0 + k, t + k, y, r, failure, out + k); break;
    case 1: zncc_detail::InterpolatedBlock<1>(left, right, x, x0 + k, t + k, y, r, failure, out + k); break;
    default: break;
  }
}

// Per-pixel statistics of the (2 r + 1)^2 window around each pixel of a CV_32F image
// (box filters, replicated border): mean, standard deviation, and 1 / (sqrt(n) sigma)
// (0 where sigma <= 1e-6, a flat window), all CV_32F, over the pixels of `rect` only
// (the whole image by default): the matrices are rect's size, pixel (x, y) of the image at
// (x - origin.x, y - origin.y). A pixel's values are those of the whole image's statistics
// (its window's sums, which the box filter takes exactly: a window's samples are the
// image's own, the border replicated only at the image's edge).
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
WindowStats ComputeWindowStats(const cv::Mat& image, int r, cv::Rect rect = cv::Rect(0, 0, -1, -1));

// ZNCC from the statistics: (sum_k l_k r_k - n mu_l mu_r) inv_l inv_r, the products in
// float, their sum in double; `failure` where either window is flat (inv = 0). The
// windows at left (x, y) and right (xr, y) must lie inside their images, and the
// statistics cover both pixels.
inline float ZnccWithStats(const cv::Mat& left, const cv::Mat& right, const WindowStats& sl, const WindowStats& sr,
                           int x, int xr, int y, float failure) {
  const float il = sl.Inv(x, y), ir = sr.Inv(xr, y);
  if (il == 0.0f || ir == 0.0f) return failure;
  const int r = sl.radius;
  double sum = 0;
  for (int dy = -r; dy <= r; ++dy) {
    const float* l = left.ptr<float>(y + dy) + x;
    const float* rr = right.ptr<float>(y + dy) + xr;
    for (int dx = -r; dx <= r; ++dx) sum += l[dx] * rr[dx];
  }
  const double n = (2 * r + 1) * (2 * r + 1);
  return static_cast<float>((sum - n * sl.Mean(x, y) * sr.Mean(xr, y)) * il * ir);
}

}  // namespace stepover::pipeline
