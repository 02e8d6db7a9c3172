#include "pipeline/robust/obstacle_cluster.h"

#include <algorithm>
#include <limits>

#include <opencv2/core.hpp>

#include "core/error.h"
#include "core/stage_timer.h"
#include "pipeline/robust/robust_pcl.h"

namespace stepover::pipeline {

void ObstacleClusterOptions::Check() const {
  STEPOVER_CHECK_GT(min_height, 0);
  STEPOVER_CHECK_GT(max_height, min_height);
  STEPOVER_CHECK_GT(cluster_tolerance, 0);
  STEPOVER_CHECK_GE(min_cluster_points, 1);
  STEPOVER_CHECK_GE(max_cluster_points, min_cluster_points);
  STEPOVER_CHECK_GT(path_half_width, 0);
  STEPOVER_CHECK_GT(max_distance, 0);
  STEPOVER_CHECK_GE(merge_distance, 0);
  STEPOVER_CHECK_GT(max_merged_extent, 0);
  STEPOVER_CHECK_GE(min_merge_points, 0);
  STEPOVER_CHECK_GE(disparity_sigma_px, 0);
  STEPOVER_CHECK_GE(height_sigmas, 0);
  STEPOVER_CHECK_GE(outlier_mean_k, 0);
  STEPOVER_CHECK_GT(outlier_stddev, 0);
}

nlohmann::json ObstacleClusterResult::Figures() const {
  nlohmann::json j = {{"found", found}, {"above_floor", above_floor}, {"clusters", clusters},
                      {"in_path", in_path}, {"merged", merged}, {"points", points.size()}, {"nearest_x", nearest_x}};
  if (!reason.empty()) j["reason"] = reason;
  return j;
}

double ObstacleClusterOptions::HeightThreshold(double depth, double focal_baseline) const {
  if (focal_baseline <= 0 || height_sigmas <= 0) return min_height;
  return std::max(min_height, height_sigmas * depth * depth * disparity_sigma_px / focal_baseline);
}

ObstacleClusterResult ClusterObstacle(const Cloud& cloud, const FloorFrame& frame,
                                      const ObstacleClusterOptions& options, double focal_baseline) {
  options.Check();
  StageTimer timer;
  ObstacleClusterResult res;
  std::vector<Eigen::Vector3f> above;  // what PCL clusters: the floor-frame points in float
  std::vector<int> above_index;
  std::vector<Eigen::Vector3d> above_floor_frame;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d q = frame.FromCamera(cloud.xyz[i]);
    if (q.z() < options.HeightThreshold(cloud.xyz[i].z(), focal_baseline)) {
      res.floor_points.push_back(q);
      continue;
    }
    if (q.z() > options.max_height) continue;
    above.emplace_back(float(q.x()), float(q.y()), float(q.z()));
    above_index.push_back(static_cast<int>(i));
    above_floor_frame.push_back(q);
  }
  res.above_floor = static_cast<int>(above.size());
  if (options.outlier_mean_k > 0 && static_cast<int>(above.size()) > options.outlier_mean_k) {
    const std::vector<int> kept = RobustPcl().outlier_indices(above, options.outlier_mean_k, options.outlier_stddev);
    std::vector<Eigen::Vector3f> a;
    std::vector<int> ai;
    std::vector<Eigen::Vector3d> af;
    for (const auto k : kept) {
      a.push_back(above[k]);
      ai.push_back(above_index[k]);
      af.push_back(above_floor_frame[k]);
    }
    above = std::move(a), above_index = std::move(ai), above_floor_frame = std::move(af);
  }
  if (static_cast<int>(above.size()) < options.min_cluster_points) {
    res.reason = "too few points above the floor (" + std::to_string(above.size()) + " higher than " +
                 cv::format("%.3f", options.min_height) + " m and " + cv::format("%.0f", options.height_sigmas) +
                 " depth sigmas; " + std::to_string(options.min_cluster_points) + " needed)";
    res.ms = timer.ms();
    return res;
  }
  const int min_merge = options.min_merge_points > 0 ? std::min(options.min_merge_points, options.min_cluster_points)
                                                     : options.min_cluster_points;
  const std::vector<std::vector<int>> clusters =
      RobustPcl().euclidean_clusters(above, options.cluster_tolerance, min_merge, options.max_cluster_points);
  res.clusters = 0;
  for (const auto& c : clusters) res.clusters += static_cast<int>(c.size()) >= options.min_cluster_points;

  // The cluster in the walking path (its centroid within the path) nearest ahead.
  int best = -1;
  double best_x = std::numeric_limits<double>::infinity();
  for (size_t c = 0; c < clusters.size(); ++c) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    double xmin = std::numeric_limits<double>::infinity();
    for (int k : clusters[c]) {
      mean += above_floor_frame[k];
      xmin = std::min(xmin, above_floor_frame[k].x());
    }
    mean /= static_cast<double>(clusters[c].size());
    if (static_cast<int>(clusters[c].size()) < options.min_cluster_points) continue;  // merged only
    if (std::abs(mean.y()) > options.path_half_width || mean.x() <= 0 || xmin > options.max_distance) continue;
    ++res.in_path;
    if (xmin < best_x) best_x = xmin, best = static_cast<int>(c);
  }
  if (best < 0) {
    res.reason = res.clusters == 0 ? "points above the floor form no cluster of " +
                                        std::to_string(options.min_cluster_points) + "+ points"
                                  : "no cluster in the walking path (" + std::to_string(clusters.size()) +
                                        " outside it)";
    res.ms = timer.ms();
    return res;
  }
  res.found = true;
  res.nearest_x = best_x;
  // Merge the clusters whose footprints come within merge_distance of the chosen one.
  struct Rect2 {
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  };
  std::vector<Rect2> rect(clusters.size());
  for (size_t c = 0; c < clusters.size(); ++c)
    for (int k : clusters[c]) {
      const auto& q = above_floor_frame[k];
      rect[c].x0 = std::min(rect[c].x0, q.x()), rect[c].x1 = std::max(rect[c].x1, q.x());
      rect[c].y0 = std::min(rect[c].y0, q.y()), rect[c].y1 = std::max(rect[c].y1, q.y());
    }
  std::vector<bool> taken(clusters.size(), false);
  taken[best] = true;
  Rect2 acc = rect[best];
  for (bool grew = options.merge_distance > 0 || options.merge_all; grew;) {
    grew = false;
    for (size_t c = 0; c < clusters.size(); ++c) {
      if (taken[c]) continue;
      const double m = options.merge_distance;
      if (!options.merge_all && (rect[c].x0 > acc.x1 + m || rect[c].x1 < acc.x0 - m || rect[c].y0 > acc.y1 + m || rect[c].y1 < acc.y0 - m))
        continue;
      if (std::max(acc.x1, rect[c].x1) - std::min(acc.x0, rect[c].x0) > options.max_merged_extent ||
          std::max(acc.y1, rect[c].y1) - std::min(acc.y0, rect[c].y0) > options.max_merged_extent)
        continue;
      taken[c] = true, grew = true, ++res.merged;
      acc.x0 = std::min(acc.x0, rect[c].x0), acc.x1 = std::max(acc.x1, rect[c].x1);
      acc.y0 = std::min(acc.y0, rect[c].y0), acc.y1 = std::max(acc.y1, rect[c].y1);
    }
  }
  for (size_t c = 0; c < clusters.size(); ++c) {
    if (!taken[c]) continue;
    for (int k : clusters[c]) {
      res.points.push_back(above_floor_frame[k]);
      res.cloud_indices.push_back(above_index[k]);
    }
  }
  res.ms = timer.ms();
  return res;
}

}  // namespace stepover::pipeline
