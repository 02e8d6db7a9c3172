#pragma once
// The robust method's point cloud: every valid disparity through calib.yml to a 3-D
// point in the rectified left camera frame, then PCL's VoxelGrid (even density, so no
// surface outweighs another because it is nearer) and StatisticalOutlierRemoval
// (isolated mismatches). PCL stays inside point_cloud.cc.
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/calib.h"

namespace stepover::pipeline {

// Points with their left-image pixel, disparity and colour (before any filtering).
struct RawPoints {
  std::vector<Eigen::Vector3d> xyz;  // left camera frame (m)
  std::vector<cv::Vec3f> uvd;        // u, v (left pixel), d (px)
  std::vector<cv::Vec3b> bgr;        // left image colour
  size_t size() const { return xyz.size(); }
};

// A filtered cloud (left camera frame), colour per point.
struct Cloud {
  std::vector<Eigen::Vector3d> xyz;
  std::vector<cv::Vec3b> bgr;
  size_t size() const { return xyz.size(); }
};

struct PointCloudOptions {
  int stride = 1;              // use every stride-th pixel in x and y
  double min_depth = 0.05;     // drop points nearer than this (m)
  double max_depth = 3.0;      // drop points farther than this (m): far floor adds noise, not information
  double voxel_size = 0.002;   // VoxelGrid leaf (m); 0 = off
  bool outlier_removal = true; // StatisticalOutlierRemoval
  int sor_mean_k = 16;         // neighbours for the mean distance
  double sor_stddev = 2.0;     // drop points whose mean distance exceeds mean + sor_stddev * sigma
  void Check() const;
};

struct PointCloudResult {
  Cloud cloud;
  int input_points = 0, after_voxel = 0, after_outliers = 0;
  double ms = 0;
  nlohmann::json Figures() const;
};

// Linear triangulation of a rectified pair: Z = f B / (d + doffs), X = (u - cx) Z / f,
// Y = (v - cy) Z / fy (eqs. 9-12 solved in closed form for a rectified rig).
RawPoints PointsFromDisparity(const cv::Mat& disparity, const cv::Mat& left_bgr, const StereoCalib& calib,
                              const PointCloudOptions& options);

// VoxelGrid + StatisticalOutlierRemoval over `raw` (whose xyz may have been refined).
PointCloudResult BuildPointCloud(const RawPoints& raw, const PointCloudOptions& options);

}  // namespace stepover::pipeline
