// ToBgr8 / MakeStereoInput: the one conversion every in-memory caller (eval, dataset,
// tests, benches) uses to hand a rendered 16-bit pair to the stages.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "pipeline/stereo_input.h"

namespace stepover::pipeline {
namespace {
namespace stereo_input_test {

TEST(StereoInput, SixteenBitScalesFullRangeToFullRange) {
  cv::Mat m16(2, 3, CV_16UC3);
  m16.at<cv::Vec3w>(0, 0) = {0, 65535, 25700};  // 25700 = 100 * 257
  m16.at<cv::Vec3w>(0, 1) = {128, 385, 65406};  // rounding: 0.498, 1.498, 254.498
  const cv::Mat b = ToBgr8(m16);
  ASSERT_EQ(b.type(), CV_8UC3);
  EXPECT_EQ(b.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 255, 100));
  EXPECT_EQ(b.at<cv::Vec3b>(0, 1), cv::Vec3b(0, 1, 254));
}

TEST(StereoInput, GreyAndAlphaBecomeBgr) {
  cv::Mat g(1, 2, CV_8UC1, cv::Scalar(77));
  const cv::Mat b = ToBgr8(g);
  ASSERT_EQ(b.type(), CV_8UC3);
  EXPECT_EQ(b.at<cv::Vec3b>(0, 1), cv::Vec3b(77, 77, 77));
  cv::Mat a(1, 1, CV_16UC4, cv::Scalar(257, 514, 771, 0));
  const cv::Mat c = ToBgr8(a);
  ASSERT_EQ(c.type(), CV_8UC3);
  EXPECT_EQ(c.at<cv::Vec3b>(0, 0), cv::Vec3b(1, 2, 3));
}

TEST(StereoInput, EightBitBgrIsSharedNotCopied) {
  cv::Mat m(4, 4, CV_8UC3, cv::Scalar(1, 2, 3));
  EXPECT_EQ(ToBgr8(m).data, m.data);
}

TEST(StereoInput, MakeStereoInputKeepsCalibrationAndName) {
  const StereoCalib calib = MakeParallelRig(4, 4, 500, 500, 2, 2, 0.06);
  cv::Mat l(4, 4, CV_16UC3, cv::Scalar(65535, 0, 0)), r(4, 4, CV_16UC3, cv::Scalar(0, 65535, 0));
  const StereoInput in = MakeStereoInput(l, r, calib, "rendered");
  EXPECT_EQ(in.dir, "rendered");
  EXPECT_FALSE(in.rectified_here);
  EXPECT_DOUBLE_EQ(in.calib.baseline(), 0.06);
  EXPECT_EQ(in.left.at<cv::Vec3b>(3, 3), cv::Vec3b(255, 0, 0));
  EXPECT_EQ(in.right.at<cv::Vec3b>(3, 3), cv::Vec3b(0, 255, 0));
}

}  // namespace stereo_input_test
}  // namespace
}  // namespace stepover::pipeline
