#include "pipeline/robust/point_cloud.h"

#include <algorithm>
#include <cmath>

#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "core/error.h"
#include "core/stage_timer.h"

namespace stepover::pipeline {

void PointCloudOptions::Check() const {
  STEPOVER_CHECK_GE(stride, 1);
  STEPOVER_CHECK_GT(min_depth, 0);
  STEPOVER_CHECK_GT(max_depth, min_depth);
  STEPOVER_CHECK_GE(voxel_size, 0);
  STEPOVER_CHECK_GE(sor_mean_k, 2);
  STEPOVER_CHECK_GT(sor_stddev, 0);
}

nlohmann::json PointCloudResult::Figures() const {
  return {{"input_points", input_points}, {"after_voxel", after_voxel}, {"after_outliers", after_outliers}};
}

RawPoints PointsFromDisparity(const cv::Mat& disparity, const cv::Mat& left_bgr, const StereoCalib& calib,
                              const PointCloudOptions& options) {
  options.Check();
  STEPOVER_CHECK(disparity.type() == CV_32F);
  const double f = calib.f(), fy = calib.P1(1, 1), cx = calib.cx(), cy = calib.cy();
  const bool colour = !left_bgr.empty() && left_bgr.type() == CV_8UC3 && left_bgr.size() == disparity.size();
  RawPoints raw;
  for (int v = 0; v < disparity.rows; v += options.stride) {
    const float* dp = disparity.ptr<float>(v);
    for (int u = 0; u < disparity.cols; u += options.stride) {
      const float d = dp[u];
      if (!std::isfinite(d) || d + calib.doffs() <= 0) continue;
      const double z = calib.DepthFromDisparity(d);
      if (z < options.min_depth || z > options.max_depth) continue;
      raw.xyz.emplace_back((u - cx) * z / f, (v - cy) * z / fy, z);
      raw.uvd.emplace_back(static_cast<float>(u), static_cast<float>(v), d);
      raw.bgr.push_back(colour ? left_bgr.at<cv::Vec3b>(v, u) : cv::Vec3b(200, 200, 200));
    }
  }
  return raw;
}

PointCloudResult BuildPointCloud(const RawPoints& raw, const PointCloudOptions& options) {
  options.Check();
  StageTimer timer;
  PointCloudResult res;
  res.input_points = static_cast<int>(raw.size());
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
  res.ms = timer.ms();
  return res;
}

}  // namespace stepover::pipeline
