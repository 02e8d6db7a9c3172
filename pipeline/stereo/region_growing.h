#pragma once
// Stage 3 of the paper's method (sec. V): dense matching by region growing. Best-first match
// propagation (Lhuillier & Quan) from the sparse matches as seeds: a priority queue on
// the ZNCC score, each accepted match proposing its neighbours at the same disparity
// +/- 1 (disparity continuity), each right pixel used once (uniqueness), textureless
// windows refused, then a parabola through the scores for the sub-pixel disparity.
// Runs inside a mask (the obstacle) or over a full frame (empty mask).
#include <functional>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

namespace stepover::pipeline {

struct RegionGrowingOptions {
  // Correlation window (2 r + 1)^2.
  int window_radius = 2;
  // Least ZNCC to accept a propagated match, and a seed.
  double min_zncc = 0.8;
  double min_seed_zncc = 0.7;
  // Disparity continuity: a neighbour is tried at the parent's disparity +/- this (px).
  int max_disparity_step = 1;
  // Textureless rejection: least standard deviation of grey levels (0..255) in the
  // window, in both images.
  double min_texture = 1.5;
  // Each right pixel is matched at most once.
  bool uniqueness = true;
  // Accept only disparities where the score is a local maximum over d-1, d, d+1 (a
  // match on a slope of the correlation curve is not refined but dropped).
  bool require_peak = true;
  // Sub-pixel refinement: a parabola through the ZNCC at d-1, d, d+1, then (when
  // `subpixel_steps` > 0) the ZNCC against the linearly interpolated right image at
  // d + k / subpixel_steps around it, |k| <= subpixel_steps, and a parabola through the
  // best three of those (less pixel-locking than the integer parabola alone).
  bool subpixel = true;
  int subpixel_steps = 0;
  // Allowed disparity range (px); a match outside is refused.
  double min_disparity = 0.0;
  double max_disparity = 1e9;
  // Outlier filter after the growth: a disparity more than `outlier_threshold` px from
  // the median of its (2 r + 1)^2 neighbourhood's disparities is dropped (0 r = off).
  int outlier_radius = 3;
  double outlier_threshold = 1.0;
  // Eight-connected propagation (false: four neighbours).
  bool eight_connected = false;

  void Check() const;
};

struct DenseSeed {
  cv::Point2f left;  // left pixel
  float disparity = 0;
};

struct RegionGrowingResult {
  cv::Mat disparity;  // CV_32F, inf where no match
  cv::Mat score;      // CV_32F ZNCC of the accepted match, 0 where none
  int seeds_given = 0, seeds_used = 0;
  int matched = 0;          // pixels with a disparity
  int outliers_dropped = 0; // by the median filter
  int mask_area = 0;        // pixels that could be matched
  long long zncc_evaluations = 0;
  double ms = 0;
  nlohmann::json Figures() const;
};

// Seeds without SIFT: ZNCC block matching on a grid inside the mask over a disparity
// range, kept where the best score is high and clearly better than the best score
// outside +/- 1 px of it. The paper seeds from SIFT only; on weak texture and noise
// SIFT's descriptors rarely match, and this is the fallback (PaperOptions::grid_seeds).
struct GridSeedOptions {
  int step = 6;             // grid spacing (px)
  int window_radius = 5;    // (2 r + 1)^2 window
  double min_zncc = 0.8;
  double max_second_ratio = 0.9;  // second-best peak / best must stay below this
  int mask_margin = 3;      // grid points at least this far inside the mask
  void Check() const;
};
// `min_disparity(x, y)` and `max_disparity` bound the search (e.g. the floor's disparity
// at that pixel: an obstacle stands in front of the floor behind it).
std::vector<DenseSeed> GridSeeds(const cv::Mat& left, const cv::Mat& right, const cv::Mat& mask,
                                 const std::function<double(int, int)>& min_disparity, double max_disparity,
                                 const GridSeedOptions& options);

// The median outlier filter's test, by counting: whether |d - m| > t, in float against the
// double t, for m = sorted[n / 2] of n values (UpperMedianInPlace), given `below`, how many
// of the values v have d - v > t, and `above`, how many have v - d > t. d - v falls as v
// grows, so the first are the smallest values and the second the largest (v - d is -(d - v)
// exactly): m is among the first exactly when more than n / 2 are, among the second when
// at least n - n / 2 are. The same decision as sorting, without it.
inline bool BeyondUpperMedian(int n, int below, int above) { return below > n / 2 || above >= n - n / 2; }

// `left`, `right`: CV_8UC1 or CV_8UC3 (converted to grey); `mask`: CV_8U or empty.
RegionGrowingResult GrowRegions(const cv::Mat& left, const cv::Mat& right, const cv::Mat& mask,
                                const std::vector<DenseSeed>& seeds, const RegionGrowingOptions& options);

}  // namespace stepover::pipeline
