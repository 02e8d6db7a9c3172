#pragma once
// Dense disparity for the robust method: OpenCV's semi-global block matching over a
// region of interest (the obstacle and the floor around it), with sub-pixel output
// and a left-right consistency check computed from a second, right-view SGBM pass.
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

namespace stepover::pipeline {

struct SgbmOptions {
  int min_disparity = 0;       // smallest disparity searched (px)
  int num_disparities = 128;   // search range (px), a positive multiple of 16
  int block_size = 5;          // matching window edge (odd, 3..11); small windows fatten edges less
  int p1_factor = 8;           // P1 = p1_factor * block_size^2 (smoothness, +-1 px jumps)
  int p2_factor = 32;          // P2 = p2_factor * block_size^2 (larger jumps); must exceed p1_factor
  int uniqueness_ratio = 10;   // % margin of the best cost over the second best
  int speckle_window = 100;    // speckle filter: max blob size (px) treated as noise, 0 = off
  int speckle_range = 2;       // speckle filter: max disparity variation inside a blob (px)
  int pre_filter_cap = 31;     // x-gradient pre-filter clip
  // "sgbm" (5 paths), "hh" (8 paths, full), "3way" (fast: 27 % less per pass; on the broad
  // tune half 19 pairs worse by > 3 mm, 24 better, but one more unsafe decision).
  std::string mode = "sgbm";
  bool lr_check = true;        // left-right consistency check
  double lr_tolerance = 1.0;   // |d_left(x) - d_right(x - d)| allowed (px)
  // Drop pixels within this many pixels of a disparity jump > edge_jump px (SGBM fattens
  // the nearer surface over the farther one by about half a window); 0 = keep.
  int edge_erode = 1;
  double edge_jump = 2.0;
  // Textureless rejection: drop pixels whose left window has a grey-level standard
  // deviation below this (0..255); SGBM only guesses there (smoothness fills them in).
  double min_texture = 0.0;
  // Sub-pixel refinement of every kept pixel on the grey images (SGBM's 1/16 px
  // parabola on smoothed costs has "pixel locking" and fails on weak, smooth texture):
  // ZNCC over a (2r+1)^2 window at the integer disparities within +-refine_search of
  // SGBM's, the best one's parabola, then Lucas-Kanade iterations along the row on the
  // mean/contrast-normalised window. Pixels whose best ZNCC is below refine_min_zncc, or
  // whose window is flatter than refine_min_std grey levels, are dropped. 0 = off.
  // refine_search is at most kMaxRefineSearch (the ZNCC scores sit in a fixed array).
  static constexpr int kMaxRefineSearch = 30;
  int refine_radius = 4;
  int refine_search = 2;
  double refine_min_zncc = 0.7;
  double refine_min_std = 1.0;
  int refine_lk_iterations = 3;
  // Coarse-to-fine search ranges (issue 10): SGBM's cost grows with the disparities it
  // searches, and a row sees far fewer than the ROI's whole range (the floor at that row
  // and what stands on it). With band_rows > 0, a half-resolution SGBM_3WAY pass over
  // the strip (left view only) gives each band of band_rows rows its range: from the
  // band_low_quantile to the band_high_quantile of its coarse disparities in the ROI,
  // both doubled, widened by band_margin px and rounded up to a multiple of 16; a band
  // the coarse pass leaves empty searches the whole range. Both full-resolution passes
  // then run band by band, each with band_overlap rows of context above it ("sgbm" and
  // "3way" aggregate from above and along the row, "hh" from below too, which takes the
  // overlap below as well); a band's end disparity, where the whole range goes on past
  // it, is dropped (the range cut that match off); the speckle filter runs on the
  // assembled maps. 0 = one pass over the whole range.
  // Off in the robust method. There (band_rows 128, band_overlap 48, chosen on the broad
  // tune half over 64/16, 128/16 and bands over the whole range; results/accuracy.md):
  // this version moved 25-35 axis-runs by > 3 mm each way on tune, test and the default
  // sweep and cut the tails (test W max 1190 -> 725 mm); unsafe runs went 2 -> 1 on tune
  // but 1 -> 3 on test. It saved 18 % of the SGBM time on test, 4-6 % on tune and on the
  // default sweep: on 1280x720 pairs and noisy ones the coarse pass's outliers widen the
  // ranges to most of the whole (tune r103: 313 of 400 disparities; 222 with 0.99 as the
  // high quantile).
  int band_rows = 0;              // rows per band (px)
  int band_overlap = 48;          // context rows above each band (px)
  int band_margin = 6;            // px added below and above each band's coarse range
  double band_low_quantile = 0.01;
  double band_high_quantile = 1.0;
  void Check() const;
};

struct SgbmResult {
  cv::Mat disparity;      // CV_32F, full image size, inf where invalid or outside the ROI
  cv::Rect roi;           // the rectangle that was matched (left image)
  int roi_pixels = 0;     // pixels inside the ROI mask
  int valid = 0;          // valid pixels after every check
  int lr_rejected = 0;    // dropped by the left-right check
  int edge_rejected = 0;  // dropped next to disparity jumps
  int texture_rejected = 0;  // dropped as textureless
  int refined = 0;           // pixels refined to sub-pixel
  int refine_rejected = 0;   // dropped by the refinement (low ZNCC, flat window, no peak)
  double mean_refine_shift = 0;  // mean |refined - SGBM| (px)
  double ms = 0;
  // Where the time went (ms): the left-view SGBM, the right-view SGBM of the left-right
  // check, the sub-pixel refinement, the rest (checks, edges, copies).
  double left_ms = 0, right_ms = 0, refine_ms = 0;
  // Coarse-to-fine (band_rows > 0): the coarse pass's time, the bands, and the mean
  // disparities searched per output row (the whole range's num_disparities without
  // bands; the bands' context rows, matched too, are not counted).
  double coarse_ms = 0;
  int bands = 0;
  double mean_searched = 0;
  nlohmann::json Figures() const;
};

// `roi_mask`: CV_8U, non-zero where disparity is wanted (empty = the whole image).
// Matching runs only over the bounding rectangle of the mask, widened by the search
// range so that every masked pixel sees its full range. Images BGR or grey, 8-bit.
SgbmResult ComputeSgbmDisparity(const cv::Mat& left, const cv::Mat& right, const cv::Mat& roi_mask,
                                const SgbmOptions& options);

}  // namespace stepover::pipeline
