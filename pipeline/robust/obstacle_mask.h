#pragma once
// The obstacle is what stands above the floor: each pixel's height above the fitted floor
// from its disparity (FloorModel::Height, the paper's eq. 8 per pixel), thresholded at a
// few sigmas of its own noise, split into connected regions; the obstacle is the region in
// the walking path nearest the robot. Colour plays no part: a shadow or a floor texture
// lies on the floor and never enters it. A box's silhouette is convex (the projection of
// a convex solid), so the region's convex hull is its first silhouette, holes (faces too
// plain to match) included; the box fit refines it on image edges.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/geometry.h"
#include "pipeline/robust/floor_model.h"

namespace stepover::pipeline {

struct ObstacleMaskOptions {
  double min_height = 0.008;   // above the floor by at least this (m) ...
  double height_sigmas = 4.0;  // ... and this many sigmas of the pixel's height noise
  double max_height = 1.0;     // higher is not an obstacle to step over (a wall, a person) (m)
  int open_px = 1;             // opening radius against single-pixel mismatches (px, 0 = none)
  int min_area_px = 80;        // smaller regions are noise
  double min_region_height = 0.015;  // a region's 95th-percentile height must reach this (m)
  double path_half_width = 0.35;     // walking path: |Y| of the region's centroid (m, floor frame)
  double max_distance = 2.5;         // nearest point ahead at most this far (m)
  // Regions whose pixels come within this of the chosen one's hull join it: one box's
  // faces split where matching failed along an edge (px).
  int merge_px = 6;
  void Check() const;
};

struct ObstacleMaskResult {
  bool found = false;
  std::string reason;
  cv::Mat height;        // CV_32F, height above the floor (m); NaN without disparity
  cv::Mat above;         // CV_8U 255: above the floor (every region)
  cv::Mat region;        // CV_8U 255: the chosen region's pixels
  cv::Mat hull;          // CV_8U 255: its convex hull (the first silhouette)
  std::vector<cv::Point> hull_points;  // the hull polygon (left image)
  int regions = 0, in_path = 0, merged = 0;
  int region_pixels = 0, hull_pixels = 0;
  double top_height = 0;     // 95th percentile of the region's heights (m)
  double nearest_ahead = 0;  // the region's nearest point ahead of the camera (m, floor frame)
  double ms = 0;
  nlohmann::json Figures() const;
};

// `disparity`: CV_32F, inf = none. `sigma_d_px`: the matcher's noise (FloorMapResult).
ObstacleMaskResult FindObstacleAboveFloor(const cv::Mat& disparity, const FloorModel& floor, double sigma_d_px,
                                          const ObstacleMaskOptions& options);

}  // namespace stepover::pipeline
