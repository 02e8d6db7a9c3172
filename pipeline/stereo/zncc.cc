#include "pipeline/stereo/zncc.h"

#include <opencv2/imgproc.hpp>

namespace stepover::pipeline {

WindowStats ComputeWindowStats(const cv::Mat& f, int r) {
  const cv::Size k(2 * r + 1, 2 * r + 1);
  const double n = static_cast<double>(k.area());
  WindowStats s;
  s.radius = r;
  cv::Mat sq;
  cv::boxFilter(f, s.mean, CV_32F, k, cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
  cv::boxFilter(f.mul(f), sq, CV_32F, k, cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
  s.sigma.create(f.size(), CV_32F);
  s.inv.create(f.size(), CV_32F);
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) {
      const float m = s.mean.at<float>(y, x);
      const float var = std::max(0.0f, sq.at<float>(y, x) - m * m);
      const float sd = std::sqrt(var);
      s.sigma.at<float>(y, x) = sd;
      s.inv.at<float>(y, x) = sd > 1e-6f ? static_cast<float>(1.0 / (std::sqrt(n) * sd)) : 0.0f;
    }
  return s;
}

}  // namespace stepover::pipeline
