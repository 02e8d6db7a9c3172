// Eqs. 9-12 against OpenCV's DLT (cv::triangulatePoints).
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include "core/calib.h"
#include "pipeline/paper/triangulation.h"

namespace stepover::pipeline {
namespace {
namespace triangulation_test {

TEST(Triangulation, AgreesWithOpenCv) {
  const StereoCalib c = MakeParallelRig(640, 480, 600, 600, 319.5, 239.5, 0.06);
  cv::RNG rng(11);
  std::vector<cv::Point2d> p1, p2;
  std::vector<Eigen::Vector3d> truth;
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d X(rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.3), rng.uniform(0.3, 2.0));
    truth.push_back(X);
    p1.emplace_back(600 * X.x() / X.z() + 319.5, 600 * X.y() / X.z() + 239.5);
    p2.emplace_back(600 * (X.x() - 0.06) / X.z() + 319.5, 600 * X.y() / X.z() + 239.5);
  }
  cv::Mat X4;
  cv::triangulatePoints(cv::Mat(c.P1), cv::Mat(c.P2), p1, p2, X4);
  X4.convertTo(X4, CV_64F);
  double worst_cv = 0, worst_truth = 0;
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d ours = TriangulateLinear(c.P1, c.P2, p1[i], p2[i]);
    const double w = X4.at<double>(3, i);
    const Eigen::Vector3d cvx(X4.at<double>(0, i) / w, X4.at<double>(1, i) / w, X4.at<double>(2, i) / w);
    worst_cv = std::max(worst_cv, (ours - cvx).norm());
    worst_truth = std::max(worst_truth, (ours - truth[i]).norm());
  }
  std::printf("worst |ours - cv::triangulatePoints| = %.3g m, |ours - truth| = %.3g m\n", worst_cv, worst_truth);
  EXPECT_LT(worst_cv, 1e-6);
  EXPECT_LT(worst_truth, 1e-9);
}

// A general (non-rectified) pair: the least-squares solution still lands on the point.
TEST(Triangulation, GeneralRig) {
  const cv::Matx33d K(700, 0, 320, 0, 700, 240, 0, 0, 1);
  cv::Matx33d R;
  cv::Rodrigues(cv::Vec3d(0.05, -0.2, 0.02), R);
  const cv::Vec3d t(-0.1, 0.01, 0.02);
  cv::Matx34d P1 = K * cv::Matx34d::eye(), P2;
  cv::Matx34d Rt;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) Rt(r, k) = R(r, k);
    Rt(r, 3) = t[r];
  }
  P2 = K * Rt;
  const cv::Vec4d X(0.1, -0.05, 1.3, 1.0);
  const cv::Vec3d a = P1 * X, b = P2 * X;
  const Eigen::Vector3d e =
      TriangulateLinear(P1, P2, cv::Point2d(a[0] / a[2], a[1] / a[2]), cv::Point2d(b[0] / b[2], b[1] / b[2]));
  EXPECT_NEAR(e.x(), 0.1, 1e-9);
  EXPECT_NEAR(e.y(), -0.05, 1e-9);
  EXPECT_NEAR(e.z(), 1.3, 1e-9);
}

TEST(Triangulation, DisparityMapSkipsInf) {
  const StereoCalib c = MakeParallelRig(64, 48, 600, 600, 31.5, 23.5, 0.06);
  cv::Mat d(48, 64, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  d.at<float>(10, 20) = 36.0f;  // Z = 600 * 0.06 / 36 = 1 m
  const TriangulationResult t = TriangulateDisparity(d, c.P1, c.P2, TriangulationOptions{});
  ASSERT_EQ(t.points.size(), 1u);
  EXPECT_NEAR(t.points[0].z(), 1.0, 1e-12);
  EXPECT_NEAR(t.points[0].x(), (20 - 31.5) / 600.0, 1e-12);
}

}  // namespace triangulation_test
}  // namespace
}  // namespace stepover::pipeline
