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

// Per-pixel statistics of the (2 r + 1)^2 window around each pixel of a CV_32F image
// (box filters, replicated border): mean, standard deviation, and 1 / (sqrt(n) sigma)
// (0 where sigma <= 1e-6, a flat window), all CV_32F.
struct WindowStats {
  int radius = 0;
  cv::Mat mean, sigma, inv;
};
WindowStats ComputeWindowStats(const cv::Mat& image, int r);

// ZNCC from the statistics: (sum_k l_k r_k - n mu_l mu_r) inv_l inv_r, the products in
// float, their sum in double; `failure` where either window is flat (inv = 0). The
// windows at left (x, y) and right (xr, y) must lie inside their images.
inline float ZnccWithStats(const cv::Mat& left, const cv::Mat& right, const WindowStats& sl, const WindowStats& sr,
                           int x, int xr, int y, float failure) {
  const float il = sl.inv.at<float>(y, x), ir = sr.inv.at<float>(y, xr);
  if (il == 0.0f || ir == 0.0f) return failure;
  const int r = sl.radius;
  double sum = 0;
  for (int dy = -r; dy <= r; ++dy) {
    const float* l = left.ptr<float>(y + dy) + x;
    const float* rr = right.ptr<float>(y + dy) + xr;
    for (int dx = -r; dx <= r; ++dx) sum += l[dx] * rr[dx];
  }
  const double n = (2 * r + 1) * (2 * r + 1);
  return static_cast<float>((sum - n * sl.mean.at<float>(y, x) * sr.mean.at<float>(y, xr)) * il * ir);
}

}  // namespace stepover::pipeline
