// The stereo kernels (zncc.h, subpixel.h) on hand-made windows: known correlations,
// the two evaluations of ZNCC agreeing, the caller's failure value where a window is
// flat, and the parabola's vertex, clamp and refusals.
#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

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
  EXPECT_EQ(sf.inv.at<float>(10, 10), 0.0f);
  EXPECT_EQ(ZnccWithStats(flat, flat, sf, sf, 10, 10, 10, -2.0f), -2.0f);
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
