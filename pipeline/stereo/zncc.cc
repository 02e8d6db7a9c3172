#include "pipeline/stereo/zncc.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

namespace stepover::pipeline {

WindowStats ComputeWindowStats(const cv::Mat& f, int r, cv::Rect rect) {
  const cv::Rect image(0, 0, f.cols, f.rows);
  rect = AreaIn(rect, f.size());
  const cv::Size k(2 * r + 1, 2 * r + 1);
  const double n = static_cast<double>(k.area());
  WindowStats s;
  s.radius = r;
  s.origin = rect.tl();
  if (rect.empty()) return s;
  // The box filters run over rect widened by r (within the image), so that each of rect's
  // windows sees the image's own pixels; the replicated border is the image's, where the
  // widened rect meets it.
  const cv::Rect wide = cv::Rect(rect.x - r, rect.y - r, rect.width + 2 * r, rect.height + 2 * r) & image;
  const cv::Rect inner(rect.tl() - wide.tl(), rect.size());
  const cv::Mat src = f(wide);
  cv::Mat mean, sq;
  cv::boxFilter(src, mean, CV_32F, k, cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
  cv::boxFilter(src.mul(src), sq, CV_32F, k, cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
  s.mean = mean(inner).clone();
  s.sigma.create(rect.size(), CV_32F);
  s.inv.create(rect.size(), CV_32F);
  const double sqrt_n = std::sqrt(n);
  for (int y = 0; y < rect.height; ++y) {
    const float* mp = s.mean.ptr<float>(y);
    const float* qp = sq.ptr<float>(y + inner.y) + inner.x;
    float* sp = s.sigma.ptr<float>(y);
    float* ip = s.inv.ptr<float>(y);
    for (int x = 0; x < rect.width; ++x) {
      const float m = mp[x];
      const float var = std::max(0.0f, qp[x] - m * m);
      const float sd = std::sqrt(var);
      sp[x] = sd;
      ip[x] = sd > 1e-6f ? static_cast<float>(1.0 / (sqrt_n * sd)) : 0.0f;
    }
  }
  return s;
}

namespace zncc_detail {
#if defined(__x86_64__) && defined(__GNUC__)
namespace {
// Eight positions in the lanes and, with `extra`, a ninth in scalar registers in the same
// pass (its chain of additions runs while the lanes work).
__attribute__((target("avx2"))) void Block8(const cv::Mat& left, const cv::Mat& right, int x, int X,
                                            const int* x0, const float* t, int y, int r, bool extra, double* rs,
                                            double* rr, double* lr) {
  float w0a[8], w1a[8], sel[8];
  for (int k = 0; k < 8; ++k) w0a[k] = 1.0f - t[k], w1a[k] = t[k], sel[k] = x0[k] == X ? 0.0f : -1.0f;
  const __m256 w0 = _mm256_loadu_ps(w0a), w1 = _mm256_loadu_ps(w1a);
  const __m256 m = _mm256_loadu_ps(sel);  // sign bit set: the lane's x0 is X + 1
  __m256d s_lo = _mm256_setzero_pd(), s_hi = _mm256_setzero_pd(), ss_lo = _mm256_setzero_pd();
  __m256d ss_hi = _mm256_setzero_pd(), sl_lo = _mm256_setzero_pd(), sl_hi = _mm256_setzero_pd();
  // The ninth position (its own column, any).
  const float e0 = extra ? 1.0f - t[8] : 0.0f, e1 = extra ? t[8] : 0.0f;
  const int ex = extra ? x0[8] : X;
  double es = 0, ess = 0, esl = 0;
  for (int dy = -r; dy <= r; ++dy) {
    const float* a = left.ptr<float>(y + dy) + x;
    const float* b = right.ptr<float>(y + dy) + X;
    const float* eb = right.ptr<float>(y + dy) + ex;
    for (int dx = -r; dx <= r; ++dx) {
      const __m256 b0 = _mm256_broadcast_ss(b + dx), b1 = _mm256_broadcast_ss(b + dx + 1);
      const __m256 b2 = _mm256_broadcast_ss(b + dx + 2);
      const __m256 p = _mm256_blendv_ps(b0, b1, m), q = _mm256_blendv_ps(b1, b2, m);
      const __m256 v = _mm256_add_ps(_mm256_mul_ps(w0, p), _mm256_mul_ps(w1, q));
      const __m256d lo = _mm256_cvtps_pd(_mm256_castps256_ps128(v)), hi = _mm256_cvtps_pd(_mm256_extractf128_ps(v, 1));
      const __m256d u = _mm256_set1_pd(a[dx]);
      s_lo = _mm256_add_pd(s_lo, lo), s_hi = _mm256_add_pd(s_hi, hi);
      ss_lo = _mm256_add_pd(ss_lo, _mm256_mul_pd(lo, lo)), ss_hi = _mm256_add_pd(ss_hi, _mm256_mul_pd(hi, hi));
      sl_lo = _mm256_add_pd(sl_lo, _mm256_mul_pd(u, lo)), sl_hi = _mm256_add_pd(sl_hi, _mm256_mul_pd(u, hi));
      if (extra) {
        const double ue = a[dx];
        const double ve = e0 * eb[dx] + e1 * eb[dx + 1];
        es += ve, ess += ve * ve, esl += ue * ve;
      }
    }
  }
  _mm256_storeu_pd(rs, s_lo), _mm256_storeu_pd(rs + 4, s_hi);
  _mm256_storeu_pd(rr, ss_lo), _mm256_storeu_pd(rr + 4, ss_hi);
  _mm256_storeu_pd(lr, sl_lo), _mm256_storeu_pd(lr + 4, sl_hi);
  if (extra) rs[8] = es, rr[8] = ess, lr[8] = esl;
}
}  // namespace

bool InterpolatedBlock8Avx2(const cv::Mat& left, const cv::Mat& right, int x, const int* x0, const float* t, int y,
                            int r, bool extra, double* rs, double* rr, double* lr) {
  static const bool avx2 = __builtin_cpu_supports("avx2");
  if (!avx2) return false;
  const int X = *std::min_element(x0, x0 + 8);
  for (int k = 0; k < 8; ++k)
    if (x0[k] != X && x0[k] != X + 1) return false;
  // Columns X - r .. X + r + 2 are read; positions at X alone still read X + r + 1 only
  // (the blend's third column is then unused but must exist).
  if (X + r + 2 >= right.cols) return false;
  Block8(left, right, x, X, x0, t, y, r, extra, rs, rr, lr);
  return true;
}
#else
bool InterpolatedBlock8Avx2(const cv::Mat&, const cv::Mat&, int, const int*, const float*, int, int, bool, double*,
                            double*, double*) {
  return false;
}
#endif
}  // namespace zncc_detail

}  // namespace stepover::pipeline
