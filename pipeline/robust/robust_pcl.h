#pragma once
// The robust method's calls into PCL, behind a table of functions: PCL (with VTK and
// Boost) is ~60 shared libraries that every start of the program would resolve, so its
// code lives in the module stepover-pcl.so (robust_pcl_module.cc), loaded the first
// time a point cloud is filtered, a floor fitted or an obstacle clustered
// (core/module.h). The stages around these calls (point_cloud.cc, floor_fit.cc,
// obstacle_cluster.cc) stay in the program.
#include <vector>

#include <Eigen/Core>

#include "pipeline/robust/floor_fit.h"
#include "pipeline/robust/point_cloud.h"

namespace stepover::pipeline {

struct RobustPclApi {
  // BuildPointCloud's filters over `raw` (options checked): VoxelGrid when
  // options.voxel_size > 0 (in slabs along the depth), then StatisticalOutlierRemoval
  // when options.outlier_removal; sets result->cloud, after_voxel and after_outliers.
  void (*filter_cloud)(const RawPoints& raw, const PointCloudOptions& options, PointCloudResult* result);
  // FitFloor's RANSAC (seeded): a plane whose normal is within options.max_tilt_deg of
  // the camera's up axis; PCL's plane coefficients (4 when found) and inlier count.
  void (*ransac_floor)(const std::vector<Eigen::Vector3d>& xyz, const FloorFitOptions& options,
                       std::vector<float>* coefficients, int* inliers);
  // ClusterObstacle's StatisticalOutlierRemoval: the indices of the points kept.
  std::vector<int> (*outlier_indices)(const std::vector<Eigen::Vector3f>& points, int mean_k, double stddev);
  // ClusterObstacle's EuclideanClusterExtraction (k-d tree search): the clusters'
  // point indices, largest first, as PCL orders them.
  std::vector<std::vector<int>> (*euclidean_clusters)(const std::vector<Eigen::Vector3f>& points, double tolerance,
                                                     int min_size, int max_size);
};

// The table: linked into the program itself when robust_pcl_module.cc is (the
// stepover_robust_pcl object library: tests and benchmarks that link it), else from
// stepover-pcl.so, loaded once; std::runtime_error naming where it looked if missing.
const RobustPclApi& RobustPcl();

}  // namespace stepover::pipeline
