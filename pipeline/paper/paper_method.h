#pragma once
// The paper's method end to end (method.md), stages numbered as they run:
//   1. HSI segmentation (sec. III, eqs. 1-4)          pipeline/paper/hsi_segmentation.h
//   2. SIFT sparse matching + RANSAC (sec. IV.A)      pipeline/paper/sparse_matching.h
//   3. dense matching by region growing (sec. V)      pipeline/stereo/region_growing.h
//   4. height from disparity (sec. IV.B, eqs. 5-8)    pipeline/paper/height_from_disparity.h
//   5. triangulation (sec. IV.C, eqs. 9-12)           pipeline/paper/triangulation.h
//   6. extents, ratio and scale by PH (sec. IV.C)     pipeline/paper/extents.h
//   7. decision                                       core/decision.h
// The paper presents height (IV) before region growing (V); the height needs the top
// edge's disparity, which the dense map gives (SIFT leaves the edge almost bare), so
// region growing runs first. Each stage reports its figures and milliseconds.
#include <nlohmann/json.hpp>

#include "core/decision.h"
#include "pipeline/measurement.h"
#include "pipeline/paper/extents.h"
#include "pipeline/paper/height_from_disparity.h"
#include "pipeline/paper/hsi_segmentation.h"
#include "pipeline/paper/sparse_matching.h"
#include "pipeline/paper/triangulation.h"
#include "pipeline/stereo/matching_image.h"
#include "pipeline/stereo/region_growing.h"
#include "pipeline/stereo_input.h"

namespace stepover::pipeline {

struct PaperOptions {
  // The paper's defaults differ from the stages' own (full-frame, noise-free) ones where
  // an obstacle's weak texture under sensor noise needs it (measured on scenes/*.json at
  // their own settings, spp 4 + read and shot noise: results/bench_pipeline.md):
  // - matching images: the colour's principal axis in the mask (a red box's luma keeps
  //   about a third of its texture contrast) and a Gaussian blur of sigma 1.5 px (the
  //   noise is white, the texture lives at several pixels): the true match's ZNCC rises
  //   from ~0.3 to ~0.8 on paper_box;
  // - dense matcher: a 9 x 9 window, ZNCC >= 0.5, almost no texture floor, and a 15 x 15
  //   median outlier filter (wrong patches grown from a false grid seed are ~10 px wide);
  // - extents: 1 % trimmed at each end instead of 0.2 % (the noisier cloud's tails).
  PaperOptions() {
    matching_image.grey = MatchingImageOptions::Grey::kPrincipal;
    matching_image.smooth_sigma = 1.5;
    growing.window_radius = 4;
    growing.min_zncc = 0.5;
    growing.min_seed_zncc = 0.5;
    growing.min_texture = 0.2;
    growing.outlier_radius = 7;
    growing.subpixel_steps = 4;
    extents.trim_fraction = 0.01;
    // When every floor patch's mask holds its patch (the floor differs from its own
    // reference: noise or texture spreads its 4 x 4 means past HT or ST), the patches are
    // tried again with eq. 4's thresholds at least 1.5 times the patch's own 95 % quantile
    // of F and G (hsi_segmentation.h floor_spread_quantile, SegmentObstacleFreePatch).
    // Broad sweep, against none (axis-runs by > 3 mm): tune 6 better, 0 worse (r473 L 1895
    // -> 15 mm, r428 W 518 -> 10 mm), one more pair detected. Always on instead of as the
    // last resort: tune 17 better, 10 worse, and r062 lost (its patch, half shadow, spreads
    // too); 0.99 x 1, 0.99 x 1.5 and caps at twice HT and ST were worse in the envelope.
    // Test half, run once after the choice: 3 better, 0 worse (r102 L 2783 -> 93 mm), L / W
    // / H p95 586 / 344 / 100 -> 270 / 186 / 75 mm; two wild pairs now "no obstacle".
    segmentation.floor_spread_quantile = 0.95;
    segmentation.floor_spread_factor = 1.5;
  }
  HsiSegmentationOptions segmentation;
  // The paper's reference patch is obstacle-free floor: a left mask holding more than this
  // fraction of its own patch (a box's shadow on it, or the floor there unlike the rest)
  // is redone from a bottom corner's patch (hsi_segmentation.h SegmentObstacleFreePatch;
  // 0: the bottom-centre patch whatever it holds). Broad sweep, against 0 (axis-runs by
  // > 3 mm): tune 3 better, 2 worse (r062, in the envelope, 201 -> 7 mm wide; r414, a
  // muted box on a rug whose mask misses it either way, worse); test, run once after the
  // choice, 5 better, 1 worse, 3 more pairs detected, and in the envelope detected
  // 71.8 -> 76.9 %, length / width p95 404 / 250 -> 278 / 132 %.
  double seg_max_patch_fraction = 0.5;
  // The right image's search mask for SIFT: kSegmentRight segments the right image
  // against the left's floor reference (the component overlapping the left mask's
  // disparity sweep); kSweepLeft uses the left mask swept left by [0, max_disparity].
  enum class RightMask { kSegmentRight, kSweepLeft };
  RightMask right_mask = RightMask::kSegmentRight;
  // Largest disparity (px) the obstacle can have; <= 0: from the floor plane (the floor's
  // disparity at the image's bottom row, times 1.5), else 1/4 of the image width.
  double max_disparity = 0;
  // The grey images SIFT and ZNCC see (luma, or the colour's principal axis in the mask).
  MatchingImageOptions matching_image;
  SparseMatchingOptions sparse;
  RegionGrowingOptions growing;
  // Fewer SIFT matches than this: seed the growth from grid block matching as well
  // (region_growing.h GridSeeds; 0 = SIFT seeds only, the paper).
  int min_sift_seeds = 12;
  GridSeedOptions grid_seeds;
  HeightOptions height;
  TriangulationOptions triangulation;
  ExtentsOptions extents;
  RobotSpec robot;

  void Check() const;
};

// By-products kept for --debug and the tests (the Measurement carries the summary).
struct PaperDetails {
  HsiSegmentationResult seg_left, seg_right;
  SparseMatchingResult sparse;
  HeightResult height;
  RegionGrowingResult dense;
  TriangulationResult cloud;
  ExtentsResult extents;
};

Measurement MeasurePaper(const StereoInput& input, const PaperOptions& options, PaperDetails* details = nullptr);

}  // namespace stepover::pipeline
