#pragma once
// The paper's method end to end (method.md): HSI segmentation -> SIFT sparse matching ->
// height from disparity (eqs. 5-8) -> region growing -> triangulation (eqs. 9-12) ->
// extents and scale -> decision. Each stage reports its figures and milliseconds.
#include <nlohmann/json.hpp>

#include "core/decision.h"
#include "pipeline/extents.h"
#include "pipeline/height_from_disparity.h"
#include "pipeline/hsi_segmentation.h"
#include "pipeline/matching_image.h"
#include "pipeline/measurement.h"
#include "pipeline/region_growing.h"
#include "pipeline/sparse_matching.h"
#include "pipeline/stereo_input.h"
#include "pipeline/triangulation.h"

namespace stepover::pipeline {

struct PaperOptions {
  // The paper's defaults differ from the full-frame ones in the dense matcher only:
  // ZNCC >= 0.7 and almost no texture floor, since an obstacle's faces are weakly
  // textured (measured on paper_box: results/bench_pipeline.md).
  PaperOptions() {
    growing.min_zncc = 0.7;
    growing.min_texture = 0.2;
  }
  HsiSegmentationOptions segmentation;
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
  HsiSegmentation seg_left, seg_right;
  SparseMatches sparse;
  HeightEstimate height;
  DenseDisparity dense;
  Triangulation cloud;
  Extents extents;
};

Measurement MeasurePaper(const StereoInput& input, const PaperOptions& options, PaperDetails* details = nullptr);

}  // namespace stepover::pipeline
