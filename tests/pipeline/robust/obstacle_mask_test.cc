// FindObstacleAboveFloor on exact disparity maps of a floor and boxes (no rendering): the
// box is found with its silhouette and height, the nearest box in the path is chosen, a
// box beside the path or a bare floor is refused with a reason.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "pipeline/robust/obstacle_mask.h"
#include "tests/pipeline/robust/robust_synthetic.h"

namespace stepover::pipeline {
namespace {
namespace obstacle_mask_test {

using testing::SynthBox;
using testing::SynthRig;

double IoU(const cv::Mat& a, const cv::Mat& b) {
  return static_cast<double>(cv::countNonZero(a & b)) / std::max(1, cv::countNonZero(a | b));
}

TEST(ObstacleMask, FindsTheBoxAndItsHeight) {
  const SynthRig rig;
  cv::Mat truth;
  const cv::Mat d = rig.Disparity({{0.8, 0.03, 0.15, 0.10, 0.12}}, &truth);
  const FloorModel floor = FloorModel::FromPlane(rig.floor, rig.calib);
  const ObstacleMaskResult r = FindObstacleAboveFloor(d, floor, 0.1, ObstacleMaskOptions{});
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_EQ(r.in_path, 1);
  EXPECT_NEAR(r.top_height, 0.12, 0.003);
  // The hull is the box's silhouette, less the band within min_height of the floor.
  EXPECT_GT(IoU(r.hull, truth), 0.93);
  EXPECT_NEAR(r.nearest_ahead, 0.8 - 0.075, 0.01);
  // Pixel heights are exact on the box's top (eq. 8 per pixel).
  const int v = 200;
  for (int u = 0; u < 640; ++u) {
    if (truth.at<uchar>(v, u) && r.height.at<float>(v, u) > 0.119) {
      EXPECT_NEAR(r.height.at<float>(v, u), 0.12, 1e-4);
    }
  }
}

TEST(ObstacleMask, NearestBoxInThePathWins) {
  const SynthRig rig;
  const FloorModel floor = FloorModel::FromPlane(rig.floor, rig.calib);
  const cv::Mat d = rig.Disparity({{1.2, 0.0, 0.2, 0.2, 0.2}, {0.7, -0.05, 0.1, 0.1, 0.06}, {0.6, 0.6, 0.1, 0.1, 0.1}});
  const ObstacleMaskResult r = FindObstacleAboveFloor(d, floor, 0.1, ObstacleMaskOptions{});
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_GE(r.regions, 2);
  EXPECT_NEAR(r.top_height, 0.06, 0.003);
  EXPECT_NEAR(r.nearest_ahead, 0.65, 0.01);
}

TEST(ObstacleMask, BareFloorAndBoxBesideThePathAreRefused) {
  const SynthRig rig;
  const FloorModel floor = FloorModel::FromPlane(rig.floor, rig.calib);
  const ObstacleMaskResult bare = FindObstacleAboveFloor(rig.Disparity({}), floor, 0.1, ObstacleMaskOptions{});
  EXPECT_FALSE(bare.found);
  EXPECT_NE(bare.reason.find("nothing stands above the floor"), std::string::npos) << bare.reason;
  const ObstacleMaskResult beside =
      FindObstacleAboveFloor(rig.Disparity({{0.9, 0.5, 0.1, 0.1, 0.1}}), floor, 0.1, ObstacleMaskOptions{});
  EXPECT_FALSE(beside.found);
  EXPECT_NE(beside.reason.find("walking path"), std::string::npos) << beside.reason;
}

TEST(ObstacleMask, SplitFacesAreMerged) {
  // Matching failed along the box's top front edge: a 4 px band of no disparity splits it.
  const SynthRig rig;
  cv::Mat truth;
  cv::Mat d = rig.Disparity({{0.8, 0.0, 0.16, 0.16, 0.12}}, &truth);
  const cv::Rect bb = cv::boundingRect(truth);
  const int cut = bb.y + bb.height / 2;
  d.rowRange(cut, cut + 4).setTo(std::numeric_limits<float>::infinity());
  const FloorModel floor = FloorModel::FromPlane(rig.floor, rig.calib);
  const ObstacleMaskResult r = FindObstacleAboveFloor(d, floor, 0.1, ObstacleMaskOptions{});
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_GE(r.merged, 1);
  EXPECT_GT(IoU(r.hull, truth), 0.9);
}

}  // namespace obstacle_mask_test
}  // namespace
}  // namespace stepover::pipeline
