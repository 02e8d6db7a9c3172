// Floor ground truth (issue 2): every floor pixel's depth and disparity equal the
// analytic values from the camera pose and the plane Z = 0, within 1e-3 px.
#include <cmath>

#include <gtest/gtest.h>

#include "core/geometry.h"
#include "render/stereo_pair.h"
#include "test_scenes.h"

namespace stepover::render {
namespace {
namespace floor_gt_test {

// Checks one view: mask 0 pixels against the floor plane in that camera's frame.
void CheckFloor(const Scene& s, const Pose& pose, const cv::Mat& depth, const cv::Mat& disp, const cv::Mat& mask,
                long* floor_pixels, double* worst_disp, double* worst_depth_rel) {
  const Plane floor = FloorInCamera(pose);
  const double fb = s.camera.fx * s.camera.baseline;
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      if (mask.at<uint16_t>(y, x) != 0) continue;
      ++*floor_pixels;
      // n . (Z * ray) + d = 0 with ray = ((x - cx)/fx, (y - cy)/fy, 1).
      const Eigen::Vector3d ray((x - s.camera.cx) / s.camera.fx, (y - s.camera.cy) / s.camera.fy, 1.0);
      const double z = -floor.d / floor.n.dot(ray);
      ASSERT_GT(z, 0) << x << "," << y;
      const double dz = std::abs(depth.at<float>(y, x) - z) / z;
      const double dd = std::abs(disp.at<float>(y, x) - fb / z);
      *worst_depth_rel = std::max(*worst_depth_rel, dz);
      *worst_disp = std::max(*worst_disp, dd);
      ASSERT_LT(dd, 1e-3) << "disparity at " << x << "," << y;
      ASSERT_LT(dz, 1e-6) << "depth at " << x << "," << y;
    }
  }
}

void CheckScene(Scene s) {
  RenderOptions opt;
  opt.progress = false;
  const StereoPair pair = RenderStereoPair(s, opt);
  long n = 0;
  double worst_disp = 0, worst_depth = 0;
  CheckFloor(s, s.camera.LeftPose(), pair.depth_left, pair.disp0, pair.mask_left, &n, &worst_disp, &worst_depth);
  const long n_left = n;
  CheckFloor(s, s.camera.RightPose(), pair.depth_right, pair.disp1, pair.mask_right, &n, &worst_disp, &worst_depth);
  // The floor fills most of both images.
  EXPECT_GT(n_left, 0.8 * s.camera.width * s.camera.height);
  EXPECT_GT(n - n_left, 0.8 * s.camera.width * s.camera.height);
  std::printf("%s: %ld floor pixels, worst disparity error %.2e px, worst relative depth error %.2e\n",
              s.name.c_str(), n, worst_disp, worst_depth);
}

TEST(FloorGroundTruth, PaperBox) { CheckScene(testing::SmallScene("paper_box")); }

TEST(FloorGroundTruth, FullResolution) { CheckScene(testing::SmallScene("paper_box", 1.0, 1)); }

TEST(FloorGroundTruth, YawedRolledCameraOffOrigin) {
  Scene s = testing::SmallScene("wood_blue_box_yawed");
  s.camera.yaw = -8.0;
  s.camera.roll = 7.0;
  s.camera.pitch = 40.0;
  s.camera.position = Eigen::Vector3d(-0.1, 0.05, 0.55);
  s.camera.baseline = 0.12;
  CheckScene(s);
}

}  // namespace floor_gt_test
}  // namespace
}  // namespace stepover::render
