// Geometry (issue 2): the box's 8 corners, projected with cv::projectPoints through
// calib.yml, fall on the boundary of the box's region in mask_left.png within 1 px.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/calib.h"
#include "core/image_io.h"
#include "render/stereo_pair.h"
#include "test_scenes.h"

namespace stepover::render {
namespace {
namespace geometry_test {

// True when corner `i` of the box lies on a face that faces the camera centre `c`
// (a box is convex, so those are exactly its visible corners, other boxes aside).
bool CornerVisible(const Box& box, int i, const Eigen::Vector3d& c) {
  const auto k = box.Corners();
  const double yaw = Deg2Rad(box.yaw_deg);
  const Eigen::Vector3d ex(std::cos(yaw), std::sin(yaw), 0), ey(-std::sin(yaw), std::cos(yaw), 0);
  const Eigen::Vector3d mid = (k[0] + k[6]) / 2;
  const Eigen::Vector3d normals[5] = {ex, -ex, ey, -ey, Eigen::Vector3d::UnitZ()};
  const double half[5] = {box.size_x / 2, box.size_x / 2, box.size_y / 2, box.size_y / 2, box.size_z / 2};
  for (int f = 0; f < 5; ++f) {
    const Eigen::Vector3d& n = normals[f];
    const Eigen::Vector3d face_point = mid + half[f] * n;
    const bool on_face = std::abs(n.dot(k[i] - face_point)) < 1e-9;
    const bool facing = n.dot(c - face_point) > 1e-9;
    if (on_face && facing) return true;
  }
  return false;
}

void CheckCorners(const Scene& scene, const std::string& dir) {
  RenderOptions opt;
  opt.progress = false;
  WriteStereoPair(dir, RenderStereoPair(scene, opt));
  const StereoCalib calib = ReadCalibYml(dir + "/calib.yml");
  const cv::Mat mask = ReadImage(dir + "/mask_left.png");
  ASSERT_EQ(mask.type(), CV_16UC1);
  const Pose left = scene.camera.LeftPose();
  // World-to-camera for projectPoints.
  cv::Matx33d R_wc;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R_wc(r, c) = left.R(c, r);
  cv::Mat rvec;
  cv::Rodrigues(cv::Mat(R_wc), rvec);
  const Eigen::Vector3d t_wc = -left.R.transpose() * left.t;
  const cv::Mat tvec = (cv::Mat_<double>(3, 1) << t_wc.x(), t_wc.y(), t_wc.z());
  int checked = 0;
  double worst = 0;
  for (size_t b = 0; b < scene.boxes.size(); ++b) {
    const uint16_t id = static_cast<uint16_t>(b + 1);
    const Box box = scene.boxes[b].AsBox();
    std::vector<cv::Point3d> corners;
    for (const auto& c : box.Corners()) corners.emplace_back(c.x(), c.y(), c.z());
    std::vector<cv::Point2d> image;
    cv::projectPoints(corners, rvec, tvec, cv::Mat(calib.K1), calib.D1, image);
    // The region's boundary: box pixels with a 4-neighbour that is not the box.
    std::vector<cv::Point> boundary;
    for (int y = 0; y < mask.rows; ++y)
      for (int x = 0; x < mask.cols; ++x) {
        if (mask.at<uint16_t>(y, x) != id) continue;
        bool edge = x == 0 || y == 0 || x == mask.cols - 1 || y == mask.rows - 1;
        const int dx[4] = {1, -1, 0, 0}, dy[4] = {0, 0, 1, -1};
        for (int k = 0; k < 4 && !edge; ++k) edge = mask.at<uint16_t>(y + dy[k], x + dx[k]) != id;
        if (edge) boundary.emplace_back(x, y);
      }
    ASSERT_FALSE(boundary.empty()) << "box " << id << " not in the image";
    // A convex box's silhouette is the convex hull of its projected corners: the
    // hull's corners lie on the region's outline, a visible corner inside the hull
    // (the near top corner) lies inside the region.
    std::vector<cv::Point2f> image_f(image.begin(), image.end());
    std::vector<int> hull;
    cv::convexHull(image_f, hull);
    for (int i = 0; i < 8; ++i) {
      if (!CornerVisible(box, i, left.t)) continue;
      const bool on_hull = std::find(hull.begin(), hull.end(), i) != hull.end();
      // Distance to the region's outline: to the nearest boundary pixel's square
      // [x - 0.5, x + 0.5] x [y - 0.5, y + 0.5] (the region is a union of pixels).
      double best = 1e9;
      for (const cv::Point& p : boundary) {
        const double dx = std::max(0.0, std::abs(p.x - image[i].x) - 0.5);
        const double dy = std::max(0.0, std::abs(p.y - image[i].y) - 0.5);
        best = std::min(best, std::hypot(dx, dy));
      }
      if (on_hull) {
        EXPECT_LE(best, 1.0) << scene.name << " box " << id << " corner " << i << " at " << image[i];
        ++checked;
      } else {
        const int x = static_cast<int>(std::lround(image[i].x)), y = static_cast<int>(std::lround(image[i].y));
        EXPECT_EQ(mask.at<uint16_t>(y, x), id) << scene.name << " inner corner " << i;
      }
      worst = std::max(worst, on_hull ? best : 0.0);
    }
  }
  // A box seen from above has a silhouette of 6 corners.
  EXPECT_GE(checked, 6 * static_cast<int>(scene.boxes.size()));
  std::printf("%s: %d silhouette corners, worst distance to the mask outline %.3f px\n", scene.name.c_str(), checked, worst);
}

TEST(Geometry, PaperBoxCornersOnMaskBoundary) {
  CheckCorners(testing::SmallScene("paper_box", 1.0, 1), testing::TestDir("geometry_paper_box"));
}

TEST(Geometry, YawedBoxRolledCamera) {
  Scene s = testing::SmallScene("wood_blue_box_yawed", 0.5, 1);
  s.camera.roll = 6.0;
  s.camera.yaw = 4.0;
  CheckCorners(s, testing::TestDir("geometry_yawed"));
}

TEST(Geometry, TwoBoxes) { CheckCorners(testing::SmallScene("two_boxes", 0.5, 1), testing::TestDir("geometry_two")); }

}  // namespace geometry_test
}  // namespace
}  // namespace stepover::render
