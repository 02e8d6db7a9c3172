#pragma once
// Stage 4 of the paper's method (sec. IV.B, eqs. 5-8): the obstacle's height from the disparity
// of its top edge against the floor's disparity along the same line of sight,
//   PH = Hc (1 - dF / dP).
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/calib.h"

namespace stepover::pipeline {

struct HeightOptions {
  // Top-edge points: in every mask column, the pixels `edge_offset` .. `edge_offset +
  // edge_band - 1` rows below the topmost mask pixel (the edge itself has windows that
  // straddle the background); the first one with a disparity is the column's P.
  int edge_offset = 2;
  int edge_band = 6;
  // Columns this close (px) to the mask's left/right ends are skipped.
  int column_margin = 2;
  // Robust aggregation over the columns' PH.
  enum class Aggregate { kMedian, kTrimmedMean };
  Aggregate aggregate = Aggregate::kMedian;
  double trim_fraction = 0.2;  // each side, for kTrimmedMean
  int min_points = 5;

  void Check() const;
};

struct HeightResult {
  bool ok = false;
  std::string reason;
  double height = 0;       // PH (m)
  double camera_height = 0;  // Hc used (m)
  double spread = 0;       // MAD of the per-point heights (m)
  int points = 0;          // top-edge points used
  double median_dP = 0, median_dF = 0;
  std::vector<cv::Point2f> edge_pixels;  // the points P (for --debug)
  std::vector<double> heights;           // PH at each
  double ms = 0;
  nlohmann::json Figures() const;
};

// Disparity (x_left - x_right, px) the floor plane has at rectified left pixel (u, v).
// For X = Z K^-1 [u v 1]^T on n.X + d = 0: Z = -d / (n . K^-1 [u v 1]^T), and the
// disparity is f B / Z - doffs = -(f B / d) (n . K^-1 [u v 1]^T) - doffs. Returns a
// value <= 0 where the ray does not meet the floor (at or above the horizon).
double FloorDisparity(const StereoCalib& calib, double u, double v);

// Eqs. 5-8 on the top edge of `mask` with the dense disparity `disparity` (CV_32F, inf
// = none). Needs calib.floor_plane (camera_height defaults to the plane's d).
HeightResult EstimateHeight(const cv::Mat& mask, const cv::Mat& disparity, const StereoCalib& calib,
                            const HeightOptions& options);

}  // namespace stepover::pipeline
