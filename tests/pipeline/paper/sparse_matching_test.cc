// SIFT sparse matching in the obstacle masks: counts, and every final match's disparity
// against the ground truth.
#include <gtest/gtest.h>

#include <cmath>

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

// Full frame (empty masks, as `stereo --method grow` uses it) on a random-texture pair
// shifted by a known 7 px: every final match has that disparity.
TEST(SparseMatching, FullFrameKnownShift) {
  cv::RNG rng(3);
  cv::Mat big(240, 400, CV_8U);
  rng.fill(big, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(big, big, cv::Size(0, 0), 1.2);
  cv::Mat left = big(cv::Rect(40, 0, 320, 240)).clone(), right = big(cv::Rect(47, 0, 320, 240)).clone();
  // A point at big's column X is at X - 40 in the left image and X - 47 in the right: d = 7.
  const SparseMatchingResult m = MatchSparse(left, right, cv::Mat(), cv::Mat(), SparseMatchingOptions{});
  ASSERT_GE(m.inliers.size(), 50u);
  for (const auto& s : m.inliers) EXPECT_NEAR(s.disparity, 7.0, 0.2);
}

}  // namespace sparse_matching_test
}  // namespace
}  // namespace stepover::pipeline
