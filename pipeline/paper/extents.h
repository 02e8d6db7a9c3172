#pragma once
// Stage 6 of the paper's method (sec. IV.C): the obstacle's 3-D proportion. LX, LY, LZ of its
// triangulated points in the floor-aligned frame, their ratio LX : LY : LZ, and the
// real length and width as the ratio times the real height PH (eqs. 5-8).
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/calib.h"

namespace stepover::pipeline {

struct ExtentsOptions {
  // The paper's LX, LY are extents along the floor frame's X, Y, which is the box's size
  // only when it is aligned with the walk. true: X, Y are turned about Z to the
  // minimum-area rectangle of the points' footprint (cv::minAreaRect) first.
  bool align_to_footprint = true;
  // true: length/width = (LX / LZ, LY / LZ) * PH as the paper does; false: the metric
  // extents of the triangulated points.
  bool scale_by_height = true;
  // Points outside [min_height, max_height_factor * PH] above the floor are dropped
  // (matches that landed on the floor behind, or far above).
  double min_height = -0.02;
  double max_height_factor = 1.5;
  // Per floor axis, points beyond the central 96 % widened by this fraction of its
  // width on each side are dropped (stray matches along the line of sight).
  double outlier_margin = 0.1;
  // The footprint (orientation, LX, LY) from the points at least this fraction of PH
  // above the floor: a box's top face and the upper half of its sides lie over the
  // footprint, while window-straddling matches at the silhouette land on the floor
  // behind it and inflate the extents (0 = every point, the paper's literal reading).
  double footprint_min_height_frac = 0.5;
  // Fraction of points ignored at each end when taking min/max (0 = the paper's
  // Xmax - Xmin).
  double trim_fraction = 0.002;
  int min_points = 30;

  void Check() const;
};

struct ExtentsResult {
  bool ok = false;
  std::string reason;
  double LX = 0, LY = 0, LZ = 0;       // metric extents (m) in the (aligned) floor frame
  std::array<double, 3> ratio{0, 0, 0};  // LX : LY : LZ with LZ = 1
  double length = 0, width = 0, height = 0;  // reported (m), length >= width
  double yaw_deg = 0;                  // the aligned X axis from the floor frame's X
  std::array<Eigen::Vector3d, 4> footprint;  // floor frame, z = 0
  double distance = 0;                 // nearest footprint corner ahead (floor X), m
  double extent_along_walk = 0;        // footprint extent along floor X, m
  int points_in = 0, points_used = 0, points_footprint = 0;
  bool scaled_by_height = false;       // length/width = ratio * PH
  double ms = 0;
  nlohmann::json Figures() const;
};

// `points`: left camera frame; `height`: PH from eqs. 5-8 (used for the scale and the
// height filter). Needs calib.floor_plane.
ExtentsResult MeasureExtents(const std::vector<Eigen::Vector3d>& points, double height, const StereoCalib& calib,
                             const ExtentsOptions& options);

}  // namespace stepover::pipeline
