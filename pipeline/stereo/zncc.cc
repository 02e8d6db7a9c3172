#include "pipeline/stereo/zncc.h"

#include <opencv2/imgproc.hpp>

namespace stepover::pipeline {

WindowStats ComputeWindowStats(const cv::Mat& f, int r, cv::Rect rect) {
  const cv::Rect image(0, 0, f.cols, f.rows);
  rect = rect.width < 0 ? image : rect & image;
  const cv::Size k(2 * r + 1, 2 * r + 1);
  const double n = static_cast<double>(k.area());
  WindowStats s;
  s.radius = r;
  s.origin = rect.tl();
  if (rect.empty()) return s;
  // The box filters run over rect widened by r (within the image), so that each of rect's
  // windows sees the image's own pixels; the replicated border is the image's, where the
  // widened rect meets it.
  const cv::Rect wide = cv::Rect(rect.x - r, rect.y - r, rect.width + 2 * r, rect.height + 2 * r) & image;
  const cv::Rect inner(rect.tl() - wide.tl(), rect.size());
  const cv::Mat src = f(wide);
  cv::Mat mean, sq;
  cv::boxFilter(src, mean, CV_32F, k, cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
  cv::boxFilter(src.mul(src), sq, CV_32F, k, cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
  s.mean = mean(inner).clone();
  s.sigma.create(rect.size(), CV_32F);
  s.inv.create(rect.size(), CV_32F);
  const double sqrt_n = std::sqrt(n);
  for (int y = 0; y < rect.height; ++y) {
    const float* mp = s.mean.ptr<float>(y);
    const float* qp = sq.ptr<float>(y + inner.y) + inner.x;
    float* sp = s.sigma.ptr<float>(y);
    float* ip = s.inv.ptr<float>(y);
    for (int x = 0; x < rect.width; ++x) {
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
