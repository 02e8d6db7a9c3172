#pragma once
// Photometric refinement of a fitted box (issue 12 item 3: the obstacle from geometry,
// refined on the images). A box on the floor predicts the disparity of every pixel near
// it: the box's face where the pixel's ray meets the box, the floor plane elsewhere, and
// which pixels the right camera cannot see (floor behind the box, a face it sees from
// behind). Under the right box the right image, sampled at those disparities, repeats the
// left. Under a box too short its far edge's floor takes the top's pixels at the floor's
// disparity, and they do not match. Where the box's points cannot place a face (a plain
// top or face gives SGBM no disparity), its outline in both images still can.
//
// The cost of a pixel is its absolute grey-level difference, truncated. A pixel the box
// hides from the right camera costs its best match along its row (at the disparities from
// its floor's, less 4 px, to the box's largest) plus hidden_margin: a hypothesis gains
// little by hiding a pixel, and nothing by claiming a hidden pixel visible at a wrong
// disparity that happens to match. (In a flat region that leaves hidden pixels dearer by
// the margin than visible ones, which favours boxes that hide fewer of them.) Every
// pixel of the box's neighbourhood takes part, subsampled by a stride over the rectangle's
// pixels in raster order: a flat visible one costs alike under every hypothesis, and
// textured floor is the evidence that stops a face. Each side face in turn moves along
// its normal to the position of least cost (coordinate descent over the four, passes
// rounds), the floor and the height as fitted. A move is made only when it is
// significant: the paired t statistic of the per-pixel cost differences between the two
// positions (over the pixels whose cost changes) is at least min_tstat.
//
// Chosen on the broad sweep's tune half (results/accuracy.md), against the method without
// it (axis-runs better / worse by > 3 mm): without the significance test, 34 / 293 (a
// noisy floor's texture under the read noise gives a flat cost, and the descent followed
// its noise); with it at t >= 5, 31 / 31; at 8, 19 / 10; at 10, 17 / 5; at 13, 12 / 3.
// Blurred images grew right boxes (their depth edges mix box and floor differently in the
// two views), and so did a hidden pixel costing a fixed amount; a census cost moved right
// boxes too (on 17 pairs picked from both kinds).
#include <array>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/calib.h"
#include "core/geometry.h"

namespace stepover::pipeline {

struct PhotoRefineOptions {
  double search_px = 40;     // each face moves up to this far (px at the box's depth) either way
  double step_px = 1.0;      // in steps of this (px at the box's depth)
  double truncate = 24;      // a pixel's cost is at most this (grey levels)
  double hidden_margin = 1;  // a hidden pixel: its best match along the row plus this (grey levels)
  int max_pixels = 30000;    // pixels used (evenly subsampled beyond)
  int passes = 2;            // rounds over the four faces
  double min_tstat = 10;     // a move's paired t statistic must reach this
  double min_extent = 0.01;  // no extent below this (m)
  void Check() const;
};

struct PhotoRefineResult {
  bool ran = false;
  Box box;                                 // the refined box (size_x >= size_y); the input when nothing moved
  double cost_before = 0, cost_after = 0;  // mean cost per pixel
  int pixels = 0;
  // Each move made: pass, face (0 +x, 1 -x, 2 +y, 3 -y of the input box), distance
  // (m, outward positive), t statistic, pixels whose cost changed.
  struct Move {
    int pass = 0, face = 0;
    double delta = 0, tstat = 0;
    int changed = 0;
  };
  std::vector<Move> moves;
  std::array<double, 4> max_tstat = {0, 0, 0, 0};  // per face, of its best positions (made or not)
  bool swapped = false;  // the refined box's x axis is the input's y (its length the input's width)
  nlohmann::json Figures() const;
};

// `left` and `right`: the rectified pair (BGR or grey, 8-bit). `box` in `frame` (the
// floor frame from the camera's floor plane), standing on the floor; `depth`: the box's
// mean depth from the left camera (m), for the pixel-sized steps. `swapped` says the
// result's axes are the input's transposed (with an input of size_x >= size_y, as the box
// fit gives: its length is the input's width).
PhotoRefineResult RefineBoxPhotometric(const cv::Mat& left, const cv::Mat& right, const StereoCalib& calib,
                                       const FloorFrame& frame, const Box& box, double depth,
                                       const PhotoRefineOptions& options);

}  // namespace stepover::pipeline
