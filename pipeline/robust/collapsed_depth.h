#pragma once
// The depth of a box whose fit collapsed onto one face (issue 12). A fitted length or
// width of a few centimetres is a fit that took the face the disparity saw, while the
// rest of the box gave no points: a plain or weakly textured top has no disparity, or
// only a smoothed-over guess of the floor's. The box still stands behind that face, and
// the image shows where its top ends: the top's far edge is a straight grey-level step
// against the floor beyond it. This searches the extent away from the camera, with the
// face, the height and the other extent kept, for the strongest mean step along the
// projected far top edge in both views. The floor's texture averages out along a long
// straight edge; the box's does not.
#include <array>
#include <string>

#include <nlohmann/json.hpp>

#include "core/geometry.h"
#include "pipeline/robust/box_edges.h"

namespace stepover::pipeline {

struct CollapsedDepthOptions {
  double max_extent = 0.5;          // m: the largest extent searched
  double step = 0.001;              // m between the extents tried
  double min_separation_px = 4.0;   // the far edge at least this far from the near top edge (left view)
  double sample_spacing_px = 2.0;   // along the projected far edge
  double end_margin_frac = 0.15;    // no samples this close to its ends (corners, side faces)
  int min_samples = 8;              // per extent tried, over both views
  // The chosen edge's mean step along the edge's normal (grey levels per px) must be at
  // least min_strength, and min_contrast times the median over the extents tried.
  double min_strength = 2.0;
  double min_contrast = 3.0;
  // Another local peak at least this fraction of the best, outside the best's own peak,
  // makes the extent ambiguous: its 1-sigma spans both.
  double ambiguity = 0.7;
  // Floor seen on the top: of the left pixels whose ray meets the top's plane in the far
  // half of the candidate top ([extent / 2, extent] behind the face), at most this
  // fraction may see the floor (the label below). A line on the floor beyond the box (a
  // tile's joint, a plank's edge) makes a straight step as well as the top's edge does,
  // but the floor between is seen, with disparity; a top is not. 1 = no check.
  double max_floor_fraction = 0.5;
  // The extended top is verified when each of its two side edges (from the face back to
  // the far edge) shows a mean step of at least min_side_ratio times the far edge's: the
  // face's extent and the depth both place them. An unverified extension keeps its
  // extents but not their sigmas (RobustOptions::collapsed_from_edges).
  double min_side_ratio = 0.3;
  void Check() const;
};

struct CollapsedDepthResult {
  bool applied = false;
  std::string reason;        // why not, when !applied
  int axis = -1;             // the collapsed extent: 0 size_x, 1 size_y
  double before = 0;         // its fitted value (m)
  double extent = 0;         // the extent found (m)
  double sigma = 0;          // its 1-sigma (m): the peak's half width, or the span to a rival
  double score = 0;          // the chosen edge's mean step (grey levels / px)
  double median_score = 0;   // over the extents tried
  double rival = 0;          // the strongest other peak's extent (m), 0 when none
  double rival_score = 0;    // its mean step (grey levels / px)
  double floor_fraction = 0; // the chosen top's far half: the fraction of it seeing the floor
  std::array<double, 2> side_scores = {0, 0};  // the top's side edges' mean steps there
  bool verified = false;     // both at least min_side_ratio times the far edge's
  int candidates = 0;
  Box box;                   // the box with that extent, size_x >= size_y
  nlohmann::json Figures() const;
};

// `box`: the fit (floor frame, size_x >= size_y); its smaller horizontal extent is
// extended when under `collapsed_extent`. `views` project the floor frame into the
// rectified left and right images whose gradients are `images` (either may be null).
// `floor_seen` (CV_8U, the left image's size, or empty: no check): 1 where the left
// pixel's point lies on the floor.
CollapsedDepthResult ExtendCollapsedBox(const Box& box, double collapsed_extent, const std::array<BoxView, 2>& views,
                                        const std::array<const EdgeImage*, 2>& images, const cv::Mat& floor_seen,
                                        const CollapsedDepthOptions& options);

}  // namespace stepover::pipeline
