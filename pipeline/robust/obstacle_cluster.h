#pragma once
// Obstacle points (issue 4.4): those higher than a threshold above the fitted floor,
// split into clusters by pcl::EuclideanClusterExtraction; the obstacle is the cluster
// in the walking path nearest the robot. Points come out in the floor frame
// (core/geometry.h FloorFrame: origin below the camera, X forward, Z up).
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/geometry.h"
#include "pipeline/robust/point_cloud.h"

namespace stepover::pipeline {

struct ObstacleClusterOptions {
  double min_height = 0.008;      // points at least this high above the floor are obstacle (m)
  double max_height = 1.0;        // and at most this high (m): drops the far wall, ceiling
  // Far points are noisier (sigma_Z = Z^2 sigma_d / (f B)): a point is above the floor
  // only when higher than max(min_height, height_sigmas * sigma_Z) for a disparity
  // noise of disparity_sigma_px (needs f B > 0 in ClusterObstacle; 0 sigmas = off).
  double disparity_sigma_px = 0.25;
  double height_sigmas = 3.0;
  double cluster_tolerance = 0.008;  // EuclideanClusterExtraction neighbour distance (m)
  int min_cluster_points = 60;    // smaller clusters are noise
  int max_cluster_points = 1000000;
  double path_half_width = 0.30;  // walking path: |Y| <= this in the floor frame (m)
  double max_distance = 2.5;      // ignore clusters farther ahead than this (m)
  // Clusters whose footprints (floor-plane bounding boxes) come within this of the
  // chosen one are merged into it: one box's faces can split where matching failed
  // along an edge (m; 0 = no merging).
  double merge_distance = 0.015;
  // ... unless the merged footprint would grow longer than this on either floor axis (m).
  double max_merged_extent = 1e9;
  // Clusters of at least this many points (when fewer than min_cluster_points; 0 = the
  // same) may be merged into the chosen one, though too small to be chosen themselves.
  int min_merge_points = 0;
  // Take every cluster in the walking path (when the points were already restricted to
  // one segmented obstacle, its faces may split into several clusters).
  bool merge_all = false;
  // StatisticalOutlierRemoval (PCL) over the points above the floor before clustering:
  // drop those whose mean distance to their outlier_mean_k nearest exceeds the mean by
  // outlier_stddev standard deviations (0 = off; for a cloud not filtered already).
  int outlier_mean_k = 0;
  double outlier_stddev = 2.0;
  void Check() const;
  // How high above the floor a point at this depth (m) must be to stand above it (m):
  // max(min_height, height_sigmas * sigma_Z) with f B = focal_baseline (px m; 0 = no depth term).
  double HeightThreshold(double depth, double focal_baseline) const;
};

struct ObstacleClusterResult {
  bool found = false;
  std::string reason;                  // why not, when !found
  std::vector<Eigen::Vector3d> points; // the chosen cluster, floor frame
  std::vector<int> cloud_indices;      // their indices in the input cloud
  std::vector<Eigen::Vector3d> floor_points;  // every point below min_height, floor frame (free-space evidence)
  int above_floor = 0;                 // points above min_height
  int clusters = 0;                    // clusters found
  int in_path = 0;                     // of which in the walking path
  int merged = 0;                      // clusters merged into the chosen one
  double nearest_x = 0;                // the chosen cluster's nearest point ahead (m)
  double ms = 0;
  nlohmann::json Figures() const;
};

// `focal_baseline`: f B (px m) of the rig, for the depth-dependent height threshold.
ObstacleClusterResult ClusterObstacle(const Cloud& cloud, const FloorFrame& frame,
                                      const ObstacleClusterOptions& options, double focal_baseline = 0);

}  // namespace stepover::pipeline
