// SIFT sparse matching in the obstacle masks: counts, and every final match's disparity
// against the ground truth.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/paper/hsi_segmentation.h"
#include "pipeline/paper/sparse_matching.h"
#include "tests/pipeline/paper_test_util.h"

namespace stepover::pipeline {
namespace {
namespace sparse_matching_test {
using namespace paper_testing;

TEST(SparseMatching, PaperBoxInliersAgreeWithGroundTruth) {
  const render::StereoPair& p = CleanPaperBoxPair();
  const HsiSegmentationResult sl = SegmentObstacle(p.left, HsiSegmentationOptions{}, &p.calib);
  ASSERT_TRUE(sl.found);
  const HsiSegmentationResult sr = SegmentRightFromLeft(p.right, sl, HsiSegmentationOptions{}, 120);
  ASSERT_TRUE(sr.found);
  const SparseMatchingResult m = MatchSparse(p.left, p.right, sl.mask, sr.mask, SparseMatchingOptions{});
  std::printf("keypoints %zu + %zu, matches %zu, row-consistent %zu, RANSAC %zu, final %zu\n",
              m.keypoints_left.size(), m.keypoints_right.size(), m.putative.size(), m.row_consistent.size(),
              m.ransac_inliers.size(), m.inliers.size());
  EXPECT_LE(m.inliers.size(), m.ransac_inliers.size());
  EXPECT_LE(m.ransac_inliers.size(), m.row_consistent.size());
  EXPECT_LE(m.row_consistent.size(), m.putative.size());
  EXPECT_GE(m.inliers.size(), 20u);
  double worst = 0;
  for (const auto& s : m.inliers) {
    // Every keypoint lies in the masks.
    EXPECT_TRUE(sl.mask.at<uchar>(cv::Point(s.left)) != 0);
    const float gt = p.disp0.at<float>(cv::Point(static_cast<int>(std::lround(s.left.x)),
                                                 static_cast<int>(std::lround(s.left.y))));
    ASSERT_TRUE(std::isfinite(gt));
    worst = std::max(worst, static_cast<double>(std::abs(s.disparity - gt)));
  }
  std::printf("worst |d - d_gt| over the final matches: %.3f px\n", worst);
  EXPECT_LE(worst, 0.5);
}

// A 320 x 240 random-texture pair shifted by a known 7 px: a point at column X of the
// texture is at X - 40 in the left image and X - 47 in the right.
void ShiftedTexturePair(cv::Mat* left, cv::Mat* right) {
  cv::RNG rng(3);
  cv::Mat big(240, 400, CV_8U);
  rng.fill(big, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(big, big, cv::Size(0, 0), 1.2);
  *left = big(cv::Rect(40, 0, 320, 240)).clone();
  *right = big(cv::Rect(47, 0, 320, 240)).clone();
}

// Full frame (empty masks, as `stereo --method grow` uses it) on the shifted texture: every
// final match has its 7 px disparity.
TEST(SparseMatching, FullFrameKnownShift) {
  cv::Mat left, right;
  ShiftedTexturePair(&left, &right);
  const SparseMatchingResult m = MatchSparse(left, right, cv::Mat(), cv::Mat(), SparseMatchingOptions{});
  ASSERT_GE(m.inliers.size(), 50u);
  for (const auto& s : m.inliers) EXPECT_NEAR(s.disparity, 7.0, 0.2);
}

// Below 15 matches OpenCV's FM_RANSAC is LMedS, 6 ms of 7-point fits that can only drop
// matches a rectified pair's row constraint already accepted; there no fundamental
// matrix is fitted and every row-consistent match of a small patch (8-14) is kept.
TEST(SparseMatching, FewMatchesAreAllKept) {
  cv::Mat left, right;
  ShiftedTexturePair(&left, &right);
  cv::Mat mask_left = cv::Mat::zeros(left.size(), CV_8U), mask_right = mask_left.clone();
  mask_left(cv::Rect(150, 100, 16, 16)).setTo(255);
  mask_right(cv::Rect(143, 100, 16, 16)).setTo(255);
  const SparseMatchingResult m = MatchSparse(left, right, mask_left, mask_right, SparseMatchingOptions{});
  std::printf("row-consistent %zu, after RANSAC %zu, final %zu\n", m.row_consistent.size(), m.ransac_inliers.size(),
              m.inliers.size());
  ASSERT_GE(m.row_consistent.size(), 8u);
  ASSERT_LT(m.row_consistent.size(), 15u);
  EXPECT_TRUE(m.fundamental.empty());
  EXPECT_EQ(m.ransac_inliers.size(), m.row_consistent.size());
  for (const auto& s : m.row_consistent) EXPECT_NEAR(s.disparity, 7.0, 1.0);
  // For the record: OpenCV's LMedS on the same matches (the rule before).
  SparseMatchingOptions lmeds;
  lmeds.ransac_min_matches = 8;
  const SparseMatchingResult l = MatchSparse(left, right, mask_left, mask_right, lmeds);
  std::printf("with LMedS from 8 matches: %zu of %zu kept\n", l.ransac_inliers.size(), l.row_consistent.size());
  EXPECT_FALSE(l.fundamental.empty());
}

// Why: OpenCV's FM_RANSAC on fewer than 15 matches (LMedS inside) drops true ones. Ten
// exact matches of a rectified rig (rows within 0.3 px, disparities 60-70 px): the
// fundamental matrix it fits keeps only some (sparse_matching.h, ransac_min_matches).
TEST(SparseMatching, OpenCvDropsTrueMatchesBelow15) {
  cv::RNG rng(1);
  std::vector<cv::Point2f> left, right;
  for (int i = 0; i < 10; ++i) {
    const float x = rng.uniform(200.f, 400.f), y = rng.uniform(200.f, 300.f), d = rng.uniform(60.f, 70.f);
    left.push_back({x, y});
    right.push_back({x - d, y + rng.uniform(-0.3f, 0.3f)});
  }
  cv::setRNGSeed(1);
  std::vector<uchar> inliers;
  const cv::Mat F = cv::findFundamentalMat(left, right, cv::FM_RANSAC, 1.0, 0.999, 2000, inliers);
  ASSERT_FALSE(F.empty());
  std::printf("FM_RANSAC on 10 true matches kept %d\n", cv::countNonZero(inliers));
  EXPECT_LT(cv::countNonZero(inliers), 10);
}

}  // namespace sparse_matching_test
}  // namespace
}  // namespace stepover::pipeline
