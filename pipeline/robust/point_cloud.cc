#include "pipeline/robust/point_cloud.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/stage_timer.h"
#include "pipeline/robust/robust_pcl.h"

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
  RobustPcl().filter_cloud(raw, options, &res);
  res.ms = timer.ms();
  return res;
}

}  // namespace stepover::pipeline
