#pragma once
// Stage 5 of the paper's method (sec. IV.C, eqs. 9-12): each match (u1, v1) <-> (u2, v2) gives,
// after eliminating Zc1 and Zc2, four linear equations in (X, Y, Z), solved by least
// squares (Eigen).
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/image_area.h"

namespace stepover::pipeline {

struct TriangulationOptions {
  // Use every `stride`-th pixel of the dense map in x and y (1 = every dense match).
  int stride = 1;
  // Matches with a smaller disparity (px, point near infinity) are skipped.
  double min_disparity = 0.5;

  void Check() const;
};

struct TriangulationResult {
  std::vector<Eigen::Vector3d> points;  // left (rectified) camera frame, metres
  std::vector<cv::Point2f> pixels;      // their left pixels
  double mean_residual_px = 0;          // mean reprojection residual (both views)
  double ms = 0;
  nlohmann::json Figures() const;
};

// Eqs. 9-12 for one match with the 3x4 projection matrices M1, M2.
Eigen::Vector3d TriangulateLinear(const cv::Matx34d& M1, const cv::Matx34d& M2, const cv::Point2d& x1,
                                  const cv::Point2d& x2);

// Every finite disparity of `disparity` (CV_32F): (u, v) <-> (u - d, v). `area` (default:
// the whole map) holds every finite disparity there is (the caller knows); the points come
// in the same order either way.
TriangulationResult TriangulateDisparity(const cv::Mat& disparity, const cv::Matx34d& P1, const cv::Matx34d& P2,
                                         const TriangulationOptions& options,
                                         const cv::Rect& area = kWholeImage);

}  // namespace stepover::pipeline
