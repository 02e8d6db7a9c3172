// The robust method's cloud on synthetic input, no rendering: disparities through a
// known rig to points (closed form, depth limits, stride), then VoxelGrid and outlier
// removal on points placed in known voxels.
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "core/calib.h"
#include "pipeline/robust/point_cloud.h"

namespace stepover::pipeline {
namespace {
namespace point_cloud_test {

TEST(PointsFromDisparity, ClosedFormThroughTheRig) {
  const StereoCalib c = MakeParallelRig(64, 48, 60, 60, 31.5, 23.5, 0.1);  // f B = 6 px m
  cv::Mat disp(48, 64, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  disp(cv::Rect(10, 5, 20, 10)).setTo(30.0f);  // Z = 0.2 m
  disp(cv::Rect(40, 30, 4, 4)).setTo(1.0f);    // Z = 6 m: beyond max_depth
  cv::Mat left(48, 64, CV_8UC3, cv::Scalar(10, 20, 30));
  const RawPoints raw = PointsFromDisparity(disp, left, c, PointCloudOptions{});
  ASSERT_EQ(raw.size(), 200u);
  for (size_t i = 0; i < raw.size(); ++i) {
    const double u = raw.uvd[i][0], v = raw.uvd[i][1];
    EXPECT_FLOAT_EQ(raw.uvd[i][2], 30.0f);
    EXPECT_NEAR(raw.xyz[i].z(), 0.2, 1e-12);
    EXPECT_NEAR(raw.xyz[i].x(), (u - 31.5) * 0.2 / 60, 1e-12);
    EXPECT_NEAR(raw.xyz[i].y(), (v - 23.5) * 0.2 / 60, 1e-12);
    EXPECT_EQ(raw.bgr[i], cv::Vec3b(10, 20, 30));
  }
  PointCloudOptions far;
  far.max_depth = 10;
  far.stride = 2;
  EXPECT_EQ(PointsFromDisparity(disp, left, c, far).size(), 10u * 5u + 2u * 2u);
}

// 4 points around the centre of each 2 mm voxel of a 30 x 30 patch (z = 0.5 m), and
// one point 0.3 m away from everything.
RawPoints VoxelPatch(bool with_outlier) {
  RawPoints raw;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> jitter(-0.0003, 0.0003);
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j)
      for (int k = 0; k < 4; ++k) {
        const double x = 0.002 * i + 0.001 + jitter(rng), y = 0.002 * j + 0.001 + jitter(rng);
        raw.xyz.emplace_back(x, y, 0.501 + jitter(rng));
        raw.uvd.emplace_back(float(i), float(j), 10.0f);
        raw.bgr.emplace_back(100, 100, 100);
      }
  if (with_outlier) {
    raw.xyz.emplace_back(0.03, 0.03, 0.8);
    raw.uvd.emplace_back(0.0f, 0.0f, 10.0f);
    raw.bgr.emplace_back(0, 0, 255);
  }
  return raw;
}

TEST(BuildPointCloud, VoxelGridKeepsOnePointPerVoxel) {
  PointCloudOptions o;
  o.outlier_removal = false;
  const PointCloudResult r = BuildPointCloud(VoxelPatch(false), o);
  EXPECT_EQ(r.input_points, 3600);
  EXPECT_EQ(r.after_voxel, 900);
  EXPECT_EQ(r.after_outliers, 900);
  ASSERT_EQ(r.cloud.size(), 900u);
  for (const auto& p : r.cloud.xyz) {
    // The voxel's centroid: within the jitter of its centre.
    EXPECT_NEAR(std::fmod(p.x(), 0.002), 0.001, 3e-4);
    EXPECT_NEAR(p.z(), 0.501, 3e-4);
  }
  EXPECT_EQ(r.cloud.bgr[0], cv::Vec3b(100, 100, 100));
  o.voxel_size = 0;
  EXPECT_EQ(BuildPointCloud(VoxelPatch(false), o).cloud.size(), 3600u);
}

TEST(BuildPointCloud, IsolatedPointIsRemoved) {
  auto has_outlier = [](const Cloud& c) {
    for (const auto& p : c.xyz)
      if (p.z() > 0.7) return true;
    return false;
  };
  PointCloudOptions keep;
  keep.outlier_removal = false;
  const PointCloudResult a = BuildPointCloud(VoxelPatch(true), keep);
  EXPECT_EQ(a.after_voxel, 901);
  EXPECT_TRUE(has_outlier(a.cloud));
  const PointCloudResult b = BuildPointCloud(VoxelPatch(true), PointCloudOptions{});
  EXPECT_EQ(b.after_voxel, 901);
  EXPECT_FALSE(has_outlier(b.cloud));
  EXPECT_LT(b.after_outliers, 901);
  EXPECT_GT(b.after_outliers, 800);  // the patch itself stays (its rim may thin)
  EXPECT_EQ(b.after_outliers, static_cast<int>(b.cloud.size()));
}

// A full frame's cloud spans metres: at a 2 mm leaf VoxelGrid's 32-bit voxel index
// overflows and PCL leaves the cloud as it was. Filtered in slabs, two points in each
// 2 mm voxel of a sparse 4 m x 3 m x 3 m lattice become one.
TEST(BuildPointCloud, VoxelGridOverMetres) {
  RawPoints raw;
  for (double x = -2.0; x <= 2.0; x += 0.25)
    for (double y = -1.5; y <= 1.5; y += 0.25)
      for (double z = 0.1; z <= 3.1; z += 0.25)
        for (int k = 0; k < 2; ++k) {
          // Voxel centres on the 2 mm grid, the two points 0.4 mm either side.
          const Eigen::Vector3d c(std::floor(x / 0.002) * 0.002 + 0.001, std::floor(y / 0.002) * 0.002 + 0.001,
                                  std::floor(z / 0.002) * 0.002 + 0.001);
          raw.xyz.push_back(c + Eigen::Vector3d::Constant(k ? 0.0004 : -0.0004));
          raw.uvd.emplace_back(0.f, 0.f, 1.f);
          raw.bgr.emplace_back(1, 2, 3);
        }
  PointCloudOptions o;
  o.outlier_removal = false;
  const PointCloudResult r = BuildPointCloud(raw, o);
  EXPECT_EQ(r.input_points, static_cast<int>(raw.size()));
  EXPECT_EQ(2 * r.after_voxel, r.input_points);
}

}  // namespace point_cloud_test
}  // namespace
}  // namespace stepover::pipeline
