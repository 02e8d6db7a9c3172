// The SGBM wrapper on a synthetic pair, no rendering: a band-limited random texture
// and its copy shifted by a known (integer, then half-pixel) disparity. The refined
// disparities must sit on the shift, only inside the ROI; bad options name their values.
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/stats.h"
#include "pipeline/stereo/sgbm_disparity.h"

namespace stepover::pipeline {
namespace {
namespace sgbm_disparity_test {

constexpr int kW = 160, kH = 120;

// A smooth random texture kW + 40 wide (grey levels 30..220).
cv::Mat Texture(unsigned seed) {
  cv::Mat t(kH, kW + 40, CV_32F);
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.0f, 1.0f);
  for (int y = 0; y < t.rows; ++y)
    for (int x = 0; x < t.cols; ++x) t.at<float>(y, x) = n(rng);
  cv::GaussianBlur(t, t, cv::Size(0, 0), 1.2);
  cv::normalize(t, t, 30, 220, cv::NORM_MINMAX);
  return t;
}

// left(x) = T(x), right(x) = T(x + d): a point at left x is at right x - d.
void ShiftedPair(double d, cv::Mat* left, cv::Mat* right) {
  const cv::Mat t = Texture(11);
  cv::Mat mx(kH, kW, CV_32F), my(kH, kW, CV_32F), r;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) mx.at<float>(y, x) = static_cast<float>(x + d), my.at<float>(y, x) = static_cast<float>(y);
  cv::remap(t, r, mx, my, cv::INTER_LINEAR);
  t(cv::Rect(0, 0, kW, kH)).convertTo(*left, CV_8U);
  r.convertTo(*right, CV_8U);
}

SgbmOptions SmallRange() {
  SgbmOptions o;
  o.num_disparities = 32;
  return o;
}

std::vector<double> Finite(const cv::Mat& disp) {
  std::vector<double> v;
  for (int y = 0; y < disp.rows; ++y)
    for (int x = 0; x < disp.cols; ++x)
      if (std::isfinite(disp.at<float>(y, x))) v.push_back(disp.at<float>(y, x));
  return v;
}

TEST(ComputeSgbmDisparity, IntegerShift) {
  cv::Mat left, right;
  ShiftedPair(12, &left, &right);
  const SgbmResult r = ComputeSgbmDisparity(left, right, cv::Mat(), SmallRange());
  const std::vector<double> d = Finite(r.disparity);
  // Every column from the search range on (x >= 32) can be matched: most of them are.
  EXPECT_GT(r.valid, 0.7 * (kW - 32) * kH) << r.valid;
  EXPECT_EQ(r.valid, static_cast<int>(d.size()));
  EXPECT_EQ(r.roi, cv::Rect(0, 0, kW, kH));
  EXPECT_GT(r.refined, 0);
  int off = 0;
  for (double v : d) off += std::abs(v - 12) > 0.25;
  EXPECT_LT(off, 0.02 * d.size()) << off << " of " << d.size();
  EXPECT_NEAR(UpperMedian(d), 12.0, 0.02);
}

TEST(ComputeSgbmDisparity, HalfPixelShiftIsRefined) {
  cv::Mat left, right;
  ShiftedPair(12.5, &left, &right);
  const SgbmResult r = ComputeSgbmDisparity(left, right, cv::Mat(), SmallRange());
  const std::vector<double> d = Finite(r.disparity);
  ASSERT_GT(d.size(), 5000u);
  EXPECT_NEAR(UpperMedian(d), 12.5, 0.05);
  EXPECT_GT(r.mean_refine_shift, 0.0);
  // Without the refinement SGBM's own 1/16 px estimate is coarser.
  SgbmOptions raw = SmallRange();
  raw.refine_radius = 0;
  const SgbmResult u = ComputeSgbmDisparity(left, right, cv::Mat(), raw);
  EXPECT_EQ(u.refined, 0);
  EXPECT_NEAR(UpperMedian(Finite(u.disparity)), 12.5, 0.2);
}

// Lucas-Kanade, not the ZNCC parabola alone, places a shift between the pixels: at 12.3
// px the parabola's "pixel locking" leaves its estimates spread towards the integers
// (RMS 0.044 px here; Lucas-Kanade 0.027 px, the same before and after its rewrite on
// integer window sums).
TEST(ComputeSgbmDisparity, LucasKanadePlacesAFractionalShift) {
  cv::Mat left, right;
  ShiftedPair(12.3, &left, &right);
  auto rms = [](const std::vector<double>& d) {
    double s = 0;
    for (double v : d) s += (v - 12.3) * (v - 12.3);
    return std::sqrt(s / d.size());
  };
  const SgbmResult r = ComputeSgbmDisparity(left, right, cv::Mat(), SmallRange());
  const std::vector<double> d = Finite(r.disparity);
  ASSERT_GT(d.size(), 5000u);
  EXPECT_NEAR(UpperMedian(d), 12.3, 0.02);
  SgbmOptions parabola = SmallRange();
  parabola.refine_lk_iterations = 0;
  const std::vector<double> p = Finite(ComputeSgbmDisparity(left, right, cv::Mat(), parabola).disparity);
  ASSERT_GT(p.size(), 5000u);
  EXPECT_LT(rms(d), 0.7 * rms(p)) << rms(d) << " vs " << rms(p);
  EXPECT_LT(rms(d), 0.035) << rms(d);
}

TEST(ComputeSgbmDisparity, OnlyInsideTheRoi) {
  cv::Mat left, right;
  ShiftedPair(12, &left, &right);
  cv::Mat roi = cv::Mat::zeros(kH, kW, CV_8U);
  const cv::Rect box(70, 40, 50, 30);
  roi(box).setTo(255);
  const SgbmResult r = ComputeSgbmDisparity(left, right, roi, SmallRange());
  EXPECT_EQ(r.roi, box);
  EXPECT_EQ(r.roi_pixels, box.area());
  // Matching runs on the ROI's rows only; the refinement's window (radius 4) must lie
  // inside them, so the top and bottom 4 rows have none.
  EXPECT_GT(r.valid, 0.9 * (box.height - 8) * box.width);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      if (!box.contains(cv::Point(x, y))) {
        ASSERT_FALSE(std::isfinite(r.disparity.at<float>(y, x))) << x << "," << y;
      }
  EXPECT_NEAR(UpperMedian(Finite(r.disparity)), 12.0, 0.02);
}

TEST(ComputeSgbmDisparityDeathTest, BadOptionsNameTheirValues) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  SgbmOptions o;
  o.num_disparities = 20;
  EXPECT_DEATH(o.Check(), "num_disparities % 16 == 0 \\(4 vs\\. 0\\)");
  SgbmOptions m;
  m.mode = "fast";
  EXPECT_DEATH(m.Check(), "mode = \"fast\"");
  // The refinement's ZNCC scores sit in a fixed array: a wider search was an
  // out-of-bounds read from refine_search = 31 on (issue 14).
  SgbmOptions wide;
  wide.refine_search = SgbmOptions::kMaxRefineSearch + 1;
  EXPECT_DEATH(wide.Check(), "refine_search <= kMaxRefineSearch \\(31 vs\\. 30\\)");
}

// The widest search the options allow still finds the shift (under ASan: in bounds).
TEST(ComputeSgbmDisparity, WidestRefineSearch) {
  cv::Mat left, right;
  ShiftedPair(12, &left, &right);
  SgbmOptions o = SmallRange();
  o.refine_search = SgbmOptions::kMaxRefineSearch;
  o.Check();
  const SgbmResult r = ComputeSgbmDisparity(left, right, cv::Mat(), o);
  EXPECT_GT(r.refined, 1000);
  EXPECT_NEAR(UpperMedian(Finite(r.disparity)), 12.0, 0.02);
}

// A floor-like pair: the disparity grows down the image by 1/4 px per row from `d0` on
// the top row, over a smooth random texture.
constexpr int kWide = 240, kTall = 192;
double FloorTruth(double d0, int y) { return d0 + 0.25 * y; }
void FloorPair(double d0, cv::Mat* left, cv::Mat* right) {
  cv::Mat t(kTall, kWide + 160, CV_32F);
  std::mt19937 rng(5);
  std::normal_distribution<float> n(0.0f, 1.0f);
  for (int y = 0; y < t.rows; ++y)
    for (int x = 0; x < t.cols; ++x) t.at<float>(y, x) = n(rng);
  cv::GaussianBlur(t, t, cv::Size(0, 0), 1.2);
  cv::normalize(t, t, 30, 220, cv::NORM_MINMAX);
  cv::Mat mx(kTall, kWide, CV_32F), my(kTall, kWide, CV_32F), r;
  for (int y = 0; y < kTall; ++y)
    for (int x = 0; x < kWide; ++x)
      mx.at<float>(y, x) = static_cast<float>(x + 120 + FloorTruth(d0, y)), my.at<float>(y, x) = static_cast<float>(y);
  cv::remap(t, r, mx, my, cv::INTER_LINEAR);
  t(cv::Rect(120, 0, kWide, kTall)).convertTo(*left, CV_8U);
  r.convertTo(*right, CV_8U);
}

// Valid pixels of `s`; `near`: those within tol of the truth; `both`: valid in `other` too.
struct Agreement {
  int valid = 0, near = 0, both = 0;
};
Agreement Agree(const SgbmResult& s, const SgbmResult& other, double d0, double tol) {
  Agreement a;
  for (int y = 0; y < kTall; ++y)
    for (int x = 0; x < kWide; ++x) {
      const float d = s.disparity.at<float>(y, x);
      if (!std::isfinite(d)) continue;
      ++a.valid;
      a.near += std::abs(d - FloorTruth(d0, y)) < tol ? 1 : 0;
      a.both += std::isfinite(other.disparity.at<float>(y, x)) ? 1 : 0;
    }
  return a;
}

// Each row sees a few of the 96 disparities searched. Coarse-to-fine bands
// (SgbmOptions::band_rows) search at most half of them and find the same disparities
// as the one pass over the whole range, at the same pixels.
TEST(ComputeSgbmDisparity, BandsSearchWhatEachRowSees) {
  cv::Mat left, right;
  FloorPair(10, &left, &right);  // 10 .. 58 px
  SgbmOptions whole;
  whole.num_disparities = 96;
  SgbmOptions banded = whole;
  banded.band_rows = 48;
  banded.band_overlap = 16;
  const SgbmResult a = ComputeSgbmDisparity(left, right, cv::Mat(), whole);
  const SgbmResult b = ComputeSgbmDisparity(left, right, cv::Mat(), banded);
  EXPECT_EQ(a.bands, 0);
  EXPECT_DOUBLE_EQ(a.mean_searched, 96.0);
  EXPECT_EQ(b.bands, 4);  // rows 0-47, 48-95, 96-143, 144-191
  // A band's range: the 17 px its rows and context see, the coarse pass's spread, both
  // margins, rounded up to a multiple of 16: 32 or 48.
  EXPECT_LE(b.mean_searched, 48.0);
  EXPECT_GE(b.mean_searched, 32.0);
  // On the truth (the rows' shear, 1/4 px per row, leaves a few tenths of a pixel).
  const Agreement pa = Agree(a, b, 10, 0.5), pb = Agree(b, a, 10, 0.5);
  EXPECT_GT(pa.valid, kWide * kTall / 2);
  EXPECT_GT(pa.near, 0.97 * pa.valid);
  EXPECT_GT(pb.near, 0.97 * pb.valid);
  EXPECT_GT(pb.both, 0.97 * pa.valid);
}

// The same away from the image's sides, SGBM's own disparities (no refinement, no edge
// erosion), with the truth up to the top of the range (40 .. 88 of 96: the last band's
// range is clamped to it).
TEST(ComputeSgbmDisparity, BandsInsideTheImageUpToTheRange) {
  cv::Mat left, right;
  FloorPair(40, &left, &right);
  cv::Mat roi(kTall, kWide, CV_8U, cv::Scalar(0));
  roi(cv::Rect(100, 0, 120, kTall)).setTo(255);
  SgbmOptions whole;
  whole.num_disparities = 96;
  whole.refine_radius = 0;
  whole.edge_erode = 0;
  SgbmOptions banded = whole;
  banded.band_rows = 64;
  const SgbmResult a = ComputeSgbmDisparity(left, right, roi, whole);
  const SgbmResult b = ComputeSgbmDisparity(left, right, roi, banded);
  EXPECT_EQ(b.bands, 3);
  EXPECT_LT(b.mean_searched, 60.0);
  const Agreement pa = Agree(a, b, 40, 0.75), pb = Agree(b, a, 40, 0.75);
  EXPECT_GT(pa.valid, 120 * kTall / 2);
  EXPECT_GT(pb.near, 0.97 * pb.valid);
  EXPECT_GT(pb.both, 0.97 * pa.valid);
  // Nothing outside the ROI.
  for (int y = 0; y < kTall; ++y)
    for (int x = 0; x < kWide; ++x)
      if (!roi.at<uchar>(y, x)) {
        ASSERT_FALSE(std::isfinite(b.disparity.at<float>(y, x))) << x << "," << y;
      }
}

}  // namespace sgbm_disparity_test
}  // namespace
}  // namespace stepover::pipeline
