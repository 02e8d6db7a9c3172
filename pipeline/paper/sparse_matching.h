#pragma once
// Stage 2 of the paper's method (sec. IV.A): SIFT keypoints in the obstacle region of both
// images, descriptor matching (Lowe's ratio test + mutual check), then the rectified
// rig's same-row constraint and RANSAC on the fundamental matrix to drop false matches.
// An empty mask means the whole image (used over full frames by `stereo --method grow`).
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

namespace stepover::pipeline {

struct SparseMatchingOptions {
  // cv::SIFT parameters (0 features = keep all).
  int max_features = 0;
  int octave_layers = 3;
  double contrast_threshold = 0.002;  // far below SIFT's 0.04: a small, weakly textured obstacle has few strong blobs
  double edge_threshold = 10.0;
  double sigma = 1.6;
  // With a mask: run SIFT on the mask's bounding box widened by `crop_margin` px only
  // (OpenCV builds the scale pyramid over the whole image it is given and applies the
  // mask to the keypoints afterwards, so without the crop the mask saves little time).
  bool crop_to_mask = true;
  int crop_margin = 24;
  // Lowe's ratio test on the two nearest descriptors.
  double ratio = 0.8;
  // Keep a match only when it is also the right keypoint's best match.
  bool mutual_check = true;
  // Rectified rig: |y_left - y_right| <= row_tolerance (px), and a disparity in
  // [min_disparity, max_disparity] (x_left - x_right).
  double row_tolerance = 1.5;
  double min_disparity = 0.0;
  double max_disparity = 1e9;
  // RANSAC (cv::findFundamentalMat FM_RANSAC): inlier distance to the epipolar line (px)
  // and confidence, on at least ransac_min_matches row-consistent matches; with fewer,
  // only the row constraint applies. Below 15 points OpenCV 4.6's FM_RANSAC runs LMedS
  // instead, about 6 ms of 7-point fits whatever the matches (RANSAC on 16: 0.05 ms). On
  // a rectified pair every row-consistent true match already satisfies the epipolar
  // constraint, so those fits can only drop matches: 3 of 10 true ones (rows within 0.3
  // px, disparities 60-70 px; test OpenCvDropsTrueMatchesBelow15). Hence 15. On broad's tune half 3
  // of 236 paper runs changed (one width by 10 mm), on the test half 11 runs kept 1-2
  // more matches (L/W/H moved < 0.1 mm), on the default sweep one run (< 2 mm).
  bool ransac = true;
  int ransac_min_matches = 15;
  double ransac_threshold = 1.0;
  double ransac_confidence = 0.999;
  int ransac_max_iters = 2000;
  // Disparity refinement of the final matches (SIFT's keypoint positions are off by up to
  // ~1 px on weak texture): ZNCC over a (2 r + 1)^2 window along the left pixel's row,
  // at the SIFT disparity +/- refine_search px, parabola through the best three scores.
  // A match whose best score is below refine_min_zncc or at the end of the search is
  // dropped. 0 radius = off (the paper: keypoint positions as they come). The ZNCC runs
  // on a floating-point grey (8-bit rounding costs a weak texture its sub-pixel
  // precision); radius 3 rather than 4: on paper_box's slanted, creased faces a wider
  // window's fronto-parallel bias reached 0.7 px (3: 0.34 px, measured).
  int refine_radius = 3;
  int refine_search = 2;
  double refine_min_zncc = 0.5;
  // ... and a match whose window is less than this fraction inside the left mask (when
  // there is one) is dropped; so is one whose scores have no peak.
  double refine_min_mask_fraction = 0.9;
  // ... and one whose refined disparity at radius r and r + 2 differ by more than this
  // (px; 0 = no second refinement); a kept match gets the mean of the two.
  double refine_agreement = 0.25;
  // Seed of OpenCV's RNG before RANSAC (determinism).
  uint64_t seed = 1;

  void Check() const;
};

struct SparseMatch {
  cv::Point2f left, right;
  float disparity = 0;  // left.x - right.x
  float distance = 0;   // descriptor distance
  float size = 0;       // keypoint size (left)
};

struct SparseMatchingResult {
  std::vector<cv::KeyPoint> keypoints_left, keypoints_right;
  std::vector<SparseMatch> putative;   // after ratio + mutual checks
  std::vector<SparseMatch> row_consistent;  // after the same-row constraint
  std::vector<SparseMatch> ransac_inliers;  // after RANSAC
  std::vector<SparseMatch> inliers;    // the final matches (after the disparity refinement, if on)
  cv::Mat fundamental;                 // 3x3 CV_64F, empty when RANSAC was not run
  int refine_rejected = 0;
  double detect_ms = 0, match_ms = 0, ransac_ms = 0, refine_ms = 0, ms = 0;
  nlohmann::json Figures() const;
};

// `mask_left`, `mask_right`: CV_8U (non-zero = search there) or empty (whole image).
// Images: CV_8UC1 or CV_8UC3 (converted to grey).
// `refine_left`, `refine_right` (optional, CV_32F grey, same size): the images the
// disparity refinement correlates instead of the inputs' grey (e.g. the paper method's
// pre-smoothed matching images, matching_image.h).
SparseMatchingResult MatchSparse(const cv::Mat& left, const cv::Mat& right, const cv::Mat& mask_left,
                                 const cv::Mat& mask_right, const SparseMatchingOptions& options,
                                 const cv::Mat& refine_left = cv::Mat(), const cv::Mat& refine_right = cv::Mat());

}  // namespace stepover::pipeline
