// The module stepover-pcl.so (robust_pcl.h): every call the robust method makes into
// PCL. Built twice from this one file: into the module, which the program loads on first
// use, and as the object library stepover_robust_pcl, which tests and benchmarks may link
// instead (then RobustPcl() finds the table in the program itself).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <vector>

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "core/geometry.h"
#include "pipeline/robust/robust_pcl.h"

namespace stepover::pipeline {
namespace {

void FilterCloud(const RawPoints& raw, const PointCloudOptions& options, PointCloudResult* result) {
  PointCloudResult& res = *result;
  using PointT = pcl::PointXYZRGB;
  pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
  cloud->reserve(raw.size());
  for (size_t i = 0; i < raw.size(); ++i) {
    PointT p;
    p.x = static_cast<float>(raw.xyz[i].x());
    p.y = static_cast<float>(raw.xyz[i].y());
    p.z = static_cast<float>(raw.xyz[i].z());
    p.b = raw.bgr[i][0], p.g = raw.bgr[i][1], p.r = raw.bgr[i][2];
    cloud->push_back(p);
  }
  if (options.voxel_size > 0 && !cloud->empty()) {
    // VoxelGrid indexes its voxels with 32-bit integers: a full frame's cloud (metres
    // across at 2 mm) overflows them, and PCL then leaves it unfiltered. Filter it in
    // slabs along the depth, each small enough (a voxel lies in one slab: the slabs
    // start at multiples of the leaf).
    const double leaf = options.voxel_size;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (const auto& p : raw.xyz) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    const double cells_xy = (std::floor((hi.x() - lo.x()) / leaf) + 1) * (std::floor((hi.y() - lo.y()) / leaf) + 1);
    const double max_cells = 1e9;  // under 2^31 with margin
    const int slab_cells = std::max(1, static_cast<int>(std::min(1e9, max_cells / cells_xy)));
    const double slab = slab_cells * leaf;
    const double z0 = std::floor(lo.z() / leaf) * leaf;
    const int slabs = static_cast<int>(std::floor((hi.z() - z0) / slab)) + 1;
    std::vector<pcl::PointCloud<PointT>::Ptr> parts(slabs);
    for (auto& q : parts) q.reset(new pcl::PointCloud<PointT>);
    for (const auto& p : *cloud) {
      const int k = std::clamp(static_cast<int>(std::floor((p.z - z0) / slab)), 0, slabs - 1);
      parts[k]->push_back(p);
    }
    pcl::PointCloud<PointT>::Ptr out(new pcl::PointCloud<PointT>);
    for (const auto& part : parts) {
      if (part->empty()) continue;
      pcl::PointCloud<PointT> filtered;
      pcl::VoxelGrid<PointT> grid;
      grid.setInputCloud(part);
      grid.setLeafSize(static_cast<float>(leaf), static_cast<float>(leaf), static_cast<float>(leaf));
      grid.filter(filtered);
      *out += filtered;
    }
    cloud = out;
  }
  res.after_voxel = static_cast<int>(cloud->size());
  if (options.outlier_removal && static_cast<int>(cloud->size()) > options.sor_mean_k) {
    pcl::PointCloud<PointT>::Ptr out(new pcl::PointCloud<PointT>);
    pcl::StatisticalOutlierRemoval<PointT> sor;
    sor.setInputCloud(cloud);
    sor.setMeanK(options.sor_mean_k);
    sor.setStddevMulThresh(options.sor_stddev);
    sor.filter(*out);
    cloud = out;
  }
  res.after_outliers = static_cast<int>(cloud->size());
  res.cloud.xyz.reserve(cloud->size());
  res.cloud.bgr.reserve(cloud->size());
  for (const auto& p : *cloud) {
    res.cloud.xyz.emplace_back(p.x, p.y, p.z);
    res.cloud.bgr.emplace_back(p.b, p.g, p.r);
  }
}

void RansacFloor(const std::vector<Eigen::Vector3d>& xyz, const FloorFitOptions& options,
                 std::vector<float>* coefficients, int* inlier_count) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr pc(new pcl::PointCloud<pcl::PointXYZ>);
  pc->reserve(xyz.size());
  for (const auto& p : xyz) pc->emplace_back(float(p.x()), float(p.y()), float(p.z()));

  // RANSAC plane whose normal is within max_tilt_deg of the camera's up axis.
  pcl::SACSegmentation<pcl::PointXYZ> seg;
  seg.setOptimizeCoefficients(true);
  seg.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
  seg.setAxis(Eigen::Vector3f(0, -1, 0));
  seg.setEpsAngle(Deg2Rad(options.max_tilt_deg));
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setDistanceThreshold(options.distance_threshold);
  seg.setMaxIterations(options.max_iterations);
  seg.setInputCloud(pc);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coeff;
  std::srand(12345);  // PCL's RANSAC draws with std::rand: seed it for determinism
  seg.segment(inliers, coeff);
  *coefficients = coeff.values;
  *inlier_count = static_cast<int>(inliers.indices.size());
}

pcl::PointCloud<pcl::PointXYZ>::Ptr ToPcl(const std::vector<Eigen::Vector3f>& points) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(points.size());
  for (const auto& p : points) cloud->emplace_back(p.x(), p.y(), p.z());
  return cloud;
}

std::vector<int> OutlierIndices(const std::vector<Eigen::Vector3f>& points, int mean_k, double stddev) {
  pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
  sor.setInputCloud(ToPcl(points));
  sor.setMeanK(mean_k);
  sor.setStddevMulThresh(stddev);
  pcl::Indices kept;
  sor.filter(kept);
  return std::vector<int>(kept.begin(), kept.end());
}

std::vector<std::vector<int>> EuclideanClusters(const std::vector<Eigen::Vector3f>& points, double tolerance,
                                                int min_size, int max_size) {
  const pcl::PointCloud<pcl::PointXYZ>::Ptr cloud = ToPcl(points);
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  tree->setInputCloud(cloud);
  std::vector<pcl::PointIndices> clusters;
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(tolerance);
  ec.setMinClusterSize(min_size);
  ec.setMaxClusterSize(max_size);
  ec.setSearchMethod(tree);
  ec.setInputCloud(cloud);
  ec.extract(clusters);
  std::vector<std::vector<int>> out;
  out.reserve(clusters.size());
  for (const auto& c : clusters) out.emplace_back(c.indices.begin(), c.indices.end());
  return out;
}

const RobustPclApi kApi{FilterCloud, RansacFloor, OutlierIndices, EuclideanClusters};

}  // namespace
}  // namespace stepover::pipeline

extern "C" __attribute__((visibility("default"))) const void* stepover_robust_pcl_api() {
  return &stepover::pipeline::kApi;
}
