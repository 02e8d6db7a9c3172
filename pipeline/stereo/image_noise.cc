#include "pipeline/stereo/image_noise.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace stepover::pipeline {

double EstimateImageNoise(const cv::Mat& image, const ImageNoiseOptions& o) {
  STEPOVER_CHECK(image.depth() == CV_8U && (image.channels() == 1 || image.channels() == 3));
  STEPOVER_CHECK(o.block >= 1 && o.quantile >= 0 && o.quantile <= 1);
  cv::Mat grey = image;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  if (grey.rows < 3 || grey.cols < 3) return 0;
  // |I * N| over the interior pixels, in int (|I * N| <= 16 * 255).
  const int rows = grey.rows - 2, cols = grey.cols - 2;
  const int by = std::max(1, rows / o.block), bx = std::max(1, cols / o.block);
  std::vector<double> sums(static_cast<size_t>(by) * bx, 0.0);
  std::vector<int> counts(sums.size(), 0);
  for (int y = 1; y <= rows; ++y) {
    const uchar *a = grey.ptr<uchar>(y - 1), *b = grey.ptr<uchar>(y), *c = grey.ptr<uchar>(y + 1);
    const int row_block = std::min(by - 1, (y - 1) / o.block);
    for (int x = 1; x <= cols; ++x) {
      const int v = (a[x - 1] + a[x + 1] + c[x - 1] + c[x + 1]) - 2 * (a[x] + c[x] + b[x - 1] + b[x + 1]) + 4 * b[x];
      const size_t k = static_cast<size_t>(row_block) * bx + std::min(bx - 1, (x - 1) / o.block);
      sums[k] += std::abs(v);
      ++counts[k];
    }
  }
  std::vector<double> sigma(sums.size());
  const double scale = std::sqrt(M_PI / 2) / 6;
  for (size_t k = 0; k < sums.size(); ++k) sigma[k] = scale * sums[k] / std::max(1, counts[k]);
  const size_t q = std::min(sigma.size() - 1, static_cast<size_t>(o.quantile * (sigma.size() - 1) + 0.5));
  std::nth_element(sigma.begin(), sigma.begin() + q, sigma.end());
  return sigma[q];
}

}  // namespace stepover::pipeline
