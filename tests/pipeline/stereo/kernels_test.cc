// The stereo kernels (zncc.h, subpixel.h) on hand-made windows: known correlations,
// the two evaluations of ZNCC agreeing, the caller's failure value where a window is
// flat, and the parabola's vertex, clamp and refusals.
#include <algorithm>
#include <cmath>
#include <random>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/stereo/subpixel.h"
#include "pipeline/stereo/zncc.h"

namespace stepover::pipeline {
namespace {
namespace kernels_test {

cv::Mat Noise(int w, int h, unsigned seed) {
  cv::Mat m(h, w, CV_32F);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 255.0f);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) m.at<float>(y, x) = u(rng);
  return m;
}

TEST(Zncc, AffineCopiesCorrelateFully) {
  const cv::Mat a = Noise(32, 16, 1);
  cv::Mat b = 3.0 * a + 20.0, c = 255.0 - a;
  EXPECT_NEAR(ZnccAt(a, b, 10, 10, 8, 3, -2), 1.0, 1e-12);
  EXPECT_NEAR(ZnccAt(a, c, 10, 10, 8, 3, -2), -1.0, 1e-12);
  // Unrelated noise: near 0 (49 samples: |z| well under 0.5).
  EXPECT_LT(std::abs(ZnccAt(a, Noise(32, 16, 2), 10, 10, 8, 3, -2)), 0.5);
}

TEST(Zncc, ShiftedWindowFindsItsMatch) {
  const cv::Mat left = Noise(40, 12, 3);
  cv::Mat right(left.size(), CV_32F, cv::Scalar(0));
  left.colRange(5, 40).copyTo(right.colRange(0, 35));  // right(x) = left(x + 5): disparity 5
  EXPECT_NEAR(ZnccAt(left, right, 20, 20 - 5, 6, 2, -2), 1.0, 1e-12);
  EXPECT_LT(ZnccAt(left, right, 20, 20 - 4, 6, 2, -2), 0.9);
}

TEST(Zncc, FlatWindowGivesTheCallersFailureValue) {
  const cv::Mat a = Noise(16, 16, 4);
  const cv::Mat flat(16, 16, CV_32F, cv::Scalar(77));
  EXPECT_EQ(ZnccAt(a, flat, 8, 8, 8, 2, -2), -2);
  EXPECT_EQ(ZnccAt(flat, a, 8, 8, 8, 2, -1), -1);
  ZnccSums s;
  for (int k = 0; k < 9; ++k) s.Add(k, 5.0);
  EXPECT_EQ(Zncc(s, 9, 0.25), 0.25);
}

TEST(Zncc, InterpolatedAtWholePixelsEqualsDirect) {
  const cv::Mat a = Noise(32, 16, 5), b = Noise(32, 16, 6);
  EXPECT_DOUBLE_EQ(ZnccInterpolatedAt(a, b, 12, 9, 0.0f, 8, 3, -2), ZnccAt(a, b, 12, 9, 8, 3, -2));
  // Half-way: the right samples are the mean of two columns.
  cv::Mat mid(b.size(), CV_32F, cv::Scalar(0));
  for (int y = 0; y < b.rows; ++y)
    for (int x = 0; x + 1 < b.cols; ++x) mid.at<float>(y, x) = 0.5f * b.at<float>(y, x) + 0.5f * b.at<float>(y, x + 1);
  EXPECT_NEAR(ZnccInterpolatedAt(a, b, 12, 9, 0.5f, 8, 3, -2), ZnccAt(a, mid, 12, 9, 8, 3, -2), 1e-12);
}

TEST(Zncc, WindowStatisticsAgreeWithTheSums) {
  const cv::Mat a = Noise(40, 30, 7);
  const cv::Mat b = 0.5 * a + 0.5 * Noise(40, 30, 8);
  const WindowStats sa = ComputeWindowStats(a, 4), sb = ComputeWindowStats(b, 4);
  EXPECT_EQ(sa.radius, 4);
  for (int y = 5; y < 25; y += 7)
    for (int x = 5; x < 35; x += 9)
      EXPECT_NEAR(ZnccWithStats(a, b, sa, sb, x, x, y, -2.0f), ZnccAt(a, b, x, x, y, 4, -2), 1e-4) << x << "," << y;
  const cv::Mat flat(40, 30, CV_32F, cv::Scalar(9));
  const WindowStats sf = ComputeWindowStats(flat, 4);
  EXPECT_EQ(sf.Inv(10, 10), 0.0f);
  EXPECT_EQ(ZnccWithStats(flat, flat, sf, sf, 10, 10, 10, -2.0f), -2.0f);
}

TEST(Zncc, ManyInterpolatedPositionsGiveEachPositionsOwnValue) {
  // Bit for bit ZnccInterpolatedAt per position, for every count of positions (blocks of
  // eight on an AVX2 machine, of four, and the rest), at positions within one pixel (two
  // columns: the AVX2 block's case) and spread over three columns.
  const cv::Mat a = Noise(48, 24, 11), b = Noise(48, 24, 12);
  for (const double spread : {0.99, 2.2})
    for (int n = 1; n <= 19; ++n) {
      std::vector<int> x0(n);
      std::vector<float> t(n);
      std::vector<double> got(n);
      for (int k = 0; k < n; ++k) {
        const double xr = 20.3 - spread / 2 + spread * k / n;
        x0[k] = static_cast<int>(std::floor(xr));
        t[k] = static_cast<float>(xr - x0[k]);
      }
      ZnccInterpolatedMany(a, b, 25, x0.data(), t.data(), n, 11, 4, -2.0, got.data());
      for (int k = 0; k < n; ++k)
        ASSERT_EQ(got[k], ZnccInterpolatedAt(a, b, 25, x0[k], t[k], 11, 4, -2.0)) << spread << " " << n << " " << k;
    }
  const cv::Mat flat(24, 48, CV_32F, cv::Scalar(3));
  int x0 = 20;
  float t = 0.25f;
  double z = 0;
  ZnccInterpolatedMany(a, flat, 25, &x0, &t, 1, 11, 4, -2.0, &z);
  EXPECT_EQ(z, -2.0);
}

TEST(Zncc, FourDisparitiesAtOnceGiveEachOwnValue) {
  // Bit for bit ZnccWithStats at each of the four disparities, on integer and float images.
  cv::Mat a = Noise(60, 30, 15), b = Noise(60, 30, 16), ai, bi;
  a.convertTo(ai, CV_8U), b.convertTo(bi, CV_8U);
  ai.convertTo(ai, CV_32F), bi.convertTo(bi, CV_32F);
  for (const auto& [l, r] : {std::pair<cv::Mat, cv::Mat>(a, b), std::pair<cv::Mat, cv::Mat>(ai, bi)})
    for (const int radius : {2, 4, 5}) {
      const WindowStats sl = ComputeWindowStats(l, radius), sr = ComputeWindowStats(r, radius);
      for (int x = 30; x < 50; x += 3)
        for (int xr0 = 10; xr0 < 30; xr0 += 7) {
          float four[4];
          ZnccWithStats4(l, r, sl, sr, x, xr0, 15, four);
          for (int k = 0; k < 4; ++k)
            ASSERT_EQ(four[k], ZnccWithStats(l, r, sl, sr, x, xr0 - k, 15, -2.0f)) << radius << " " << x << " " << k;
        }
    }
}

TEST(Zncc, WindowStatisticsOverARectAreTheWholeImages) {
  // Over a rect, within the image or reaching its edges, each pixel's statistics are the
  // whole image's, bit for bit: on integer grey levels and on a smoothed float image.
  cv::Mat grey = Noise(60, 40, 13), smooth;
  grey.convertTo(grey, CV_8U);
  grey.convertTo(grey, CV_32F);
  cv::blur(Noise(60, 40, 14), smooth, cv::Size(3, 3));
  for (const cv::Mat& img : {grey, smooth}) {
    const WindowStats whole = ComputeWindowStats(img, 4);
    for (const cv::Rect rect : {cv::Rect(10, 8, 30, 20), cv::Rect(0, 0, 12, 40), cv::Rect(45, 30, 30, 30)}) {
      const WindowStats part = ComputeWindowStats(img, 4, rect);
      const cv::Rect in = rect & cv::Rect(0, 0, img.cols, img.rows);
      EXPECT_EQ(part.origin, in.tl());
      EXPECT_EQ(part.mean.size(), in.size());
      for (int y = in.y; y < in.br().y; ++y)
        for (int x = in.x; x < in.br().x; ++x) {
          ASSERT_TRUE(part.Covers(x, y));
          ASSERT_EQ(part.Mean(x, y), whole.Mean(x, y)) << x << "," << y;
          ASSERT_EQ(part.Sigma(x, y), whole.Sigma(x, y)) << x << "," << y;
          ASSERT_EQ(part.Inv(x, y), whole.Inv(x, y)) << x << "," << y;
        }
      EXPECT_FALSE(part.Covers(in.x - 1, in.y));
    }
  }
}

TEST(ParabolaPeakOffset, VertexClampAndRefusals) {
  // z(t) = 1 - (t - 0.3)^2 sampled at -1, 0, 1: vertex at +0.3.
  auto z = [](double t) { return 1 - (t - 0.3) * (t - 0.3); };
  EXPECT_NEAR(*ParabolaPeakOffset(z(-1), z(0), z(1), 1e-9), 0.3, 1e-12);
  EXPECT_NEAR(*ParabolaPeakOffset(z(1), z(0), z(-1), 0.0), -0.3, 1e-12);  // mirrored
  EXPECT_EQ(*ParabolaPeakOffset(0.0, 1.0, 1.9, 0.0), 0.5);                 // vertex at +9.5: clamped
  EXPECT_FALSE(ParabolaPeakOffset(1.0, 0.0, 1.0, 0.0).has_value());       // a trough
  EXPECT_FALSE(ParabolaPeakOffset(0.2, 0.5, 0.8, 0.0).has_value());       // a line
  EXPECT_FALSE(ParabolaPeakOffset(0.5f, 0.5f + 2e-7f, 0.5f, 1e-6f).has_value());  // flatter than the caller's floor
}

TEST(ParabolaPeakOffset, FloatSamplesGiveTheFloatComputation) {
  // The offset is computed in double; rounded to float it equals the all-float
  // computation the float callers did before (a double holds > 2x float's precision).
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int i = 0; i < 10000; ++i) {
    const float zm = u(rng), z0 = u(rng), zp = u(rng);
    const float den = zm - 2.0f * z0 + zp;
    const auto off = ParabolaPeakOffset(zm, z0, zp, 1e-6f);
    ASSERT_EQ(off.has_value(), den < -1e-6f);
    if (off) {
      ASSERT_EQ(static_cast<float>(*off), std::clamp(0.5f * (zm - zp) / den, -0.5f, 0.5f)) << zm << " " << z0 << " " << zp;
    }
  }
}

}  // namespace kernels_test
}  // namespace
}  // namespace stepover::pipeline
