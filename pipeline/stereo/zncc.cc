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
  const double sqrt_n = std::sqrt(n);
  for (int y = 0; y < f.rows; ++y) {
    const float* mp = s.mean.ptr<float>(y);
    const float* qp = sq.ptr<float>(y);
    float* sp = s.sigma.ptr<float>(y);
    float* ip = s.inv.ptr<float>(y);
    for (int x = 0; x < f.cols; ++x) {
      const float m = mp[x];
      const float var = std::max(0.0f, qp[x] - m * m);
      const float sd = std::sqrt(var);
      sp[x] = sd;
      ip[x] = sd > 1e-6f ? static_cast<float>(1.0 / (sqrt_n * sd)) : 0.0f;
    }
  }
  return s;
}

}  // namespace stepover::pipeline
