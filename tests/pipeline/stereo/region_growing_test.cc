// Dense matching by region growing: against disp0 inside the obstacle, and over a full
// frame with a known disparity field.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/stats.h"
#include "pipeline/paper/paper_method.h"
#include "pipeline/stereo/region_growing.h"
#include "tests/pipeline/paper_test_util.h"

namespace stepover::pipeline {
namespace {
namespace region_growing_test {
using namespace paper_testing;

TEST(RegionGrowing, PaperBoxDisparityInMask) {
  const render::StereoPair& p = CleanPaperBoxPair();
  PaperDetails d;
  MeasurePaper(ToInput(p), PaperOptions{}, &d);
  ASSERT_TRUE(d.seg_left.found);
  ASSERT_GT(d.dense.matched, 0);
  // In the obstacle mask, where the ground truth is the box and the pixel is seen by
  // both cameras.
  const cv::Mat box = GtMask(p.mask_left);
  double sum = 0;
  int n = 0, bad1 = 0, eligible = 0;
  for (int y = 0; y < p.disp0.rows; ++y)
    for (int x = 0; x < p.disp0.cols; ++x) {
      if (!d.seg_left.mask.at<uchar>(y, x) || !box.at<uchar>(y, x) || p.occlusion_left.at<uchar>(y, x)) continue;
      ++eligible;
      const float e = d.dense.disparity.at<float>(y, x), g = p.disp0.at<float>(y, x);
      if (!std::isfinite(e)) continue;
      const double err = std::abs(e - g);
      sum += err;
      bad1 += err > 1.0;
      ++n;
    }
  ASSERT_GT(n, 0);
  const double mae = sum / n, b1 = 100.0 * bad1 / n, cov = static_cast<double>(n) / eligible;
  std::printf("dense in mask: %d px (coverage %.1f %%), MAE %.4f px, bad-1 %.2f %%, %.1f ms\n", n, 100 * cov, mae, b1,
              d.dense.ms);
  EXPECT_LE(mae, 0.25);
  EXPECT_LE(b1, 5.0);
  EXPECT_GE(cov, 0.6);
}

// A slanted plane of random texture (disparity 20 + 0.02 x px), full frame, seeded by
// SIFT: sub-pixel accuracy where texture is good.
TEST(RegionGrowing, FullFrameSlantedPlane) {
  const int W = 320, H = 240;
  cv::RNG rng(5);
  cv::Mat tex(H, 2 * W, CV_32F);
  rng.fill(tex, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(tex, tex, cv::Size(0, 0), 1.5);
  cv::Mat left(H, W, CV_8U), right(H, W, CV_8U), gt(H, W, CV_32F);
  cv::Mat mapx(H, W, CV_32F), mapy(H, W, CV_32F);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      gt.at<float>(y, x) = 20.0f + 0.02f * x;
      mapy.at<float>(y, x) = static_cast<float>(y);
      mapx.at<float>(y, x) = static_cast<float>(x + 100);
    }
  cv::Mat lf;
  cv::remap(tex, lf, mapx, mapy, cv::INTER_CUBIC);
  lf.convertTo(left, CV_8U);
  // Right pixel xr sees the left pixel xl with xl - d(xl) = xr: xl = (xr + 20) / 0.98.
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) mapx.at<float>(y, x) = static_cast<float>((x + 20.0) / 0.98 + 100);
  cv::Mat rf;
  cv::remap(tex, rf, mapx, mapy, cv::INTER_CUBIC);
  rf.convertTo(right, CV_8U);
  const SparseMatchingResult sm = MatchSparse(left, right, cv::Mat(), cv::Mat(), SparseMatchingOptions{});
  std::vector<DenseSeed> seeds;
  for (const auto& s : sm.inliers) seeds.push_back({s.left, s.disparity});
  ASSERT_GE(seeds.size(), 20u);
  const RegionGrowingResult dd = GrowRegions(left, right, cv::Mat(), seeds, RegionGrowingOptions{});
  double sum = 0;
  int n = 0, bad1 = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 40; x < W; ++x) {
      const float e = dd.disparity.at<float>(y, x);
      if (!std::isfinite(e)) continue;
      const double err = std::abs(e - gt.at<float>(y, x));
      sum += err, bad1 += err > 1.0, ++n;
    }
  std::printf("full frame: %d px matched of %d, MAE %.4f, bad-1 %d, %.1f ms\n", n, (W - 40) * H, sum / n, bad1, dd.ms);
  EXPECT_GT(n, 0.8 * (W - 40) * H);
  EXPECT_LT(sum / n, 0.15);
  EXPECT_LT(bad1, 0.005 * n);
}

// The median filter's counting test decides as sorting does: |d - sorted[n / 2]| > t, on
// neighbourhoods with ties, a value equal to d, and tolerances that fall on a difference.
TEST(RegionGrowing, MedianTestByCountingIsSorting) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> size(1, 60), level(0, 40);
  int decided[2] = {0, 0};
  for (int trial = 0; trial < 20000; ++trial) {
    std::vector<float> v(size(rng));
    for (float& x : v) x = level(rng) * 0.25f + (trial % 3 == 0 ? 0.1f * (level(rng) % 3) : 0.0f);
    const float d = v[rng() % v.size()];
    // A tolerance on a grid of the differences half the time, so that ties with it occur.
    const double t = trial % 2 ? 0.25 * (rng() % 12) : 0.07 * (rng() % 40);
    int below = 0, above = 0;
    for (float x : v) {
      const float e = d - x;
      below += e > t;
      above += -e > t;
    }
    std::vector<float> sorted = v;
    const bool want = std::abs(d - UpperMedianInPlace(&sorted)) > t;
    ASSERT_EQ(BeyondUpperMedian(static_cast<int>(v.size()), below, above), want)
        << "trial " << trial << ", n " << v.size() << ", d " << d << ", t " << t;
    ++decided[want];
  }
  EXPECT_GT(decided[0], 1000);  // both outcomes are exercised
  EXPECT_GT(decided[1], 1000);
}

}  // namespace region_growing_test
}  // namespace
}  // namespace stepover::pipeline
