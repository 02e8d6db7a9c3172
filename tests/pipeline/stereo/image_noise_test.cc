// The image noise estimate (pipeline/stereo/image_noise.h): Gaussian noise of a known
// sigma added to a smooth image, to one half-covered by a strong texture, and none.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "pipeline/stereo/image_noise.h"

namespace stepover::pipeline {
namespace {

// A smooth 640 x 480 ramp (grey levels 60-180), plus N(0, sigma) noise, rounded to 8 bits.
cv::Mat NoisyRamp(double sigma, uint64_t seed) {
  cv::Mat f(480, 640, CV_32F);
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) f.at<float>(y, x) = 60.0f + 120.0f * (x + y) / (f.cols + f.rows);
  cv::Mat n(f.size(), CV_32F);
  cv::RNG rng(seed);
  rng.fill(n, cv::RNG::NORMAL, 0, sigma);
  cv::Mat out;
  cv::Mat sum = f + n;
  sum.convertTo(out, CV_8U);
  return out;
}

TEST(ImageNoise, RecoversTheSigmaOfGaussianNoise) {
  for (const double sigma : {2.0, 5.0, 10.0}) {
    const double est = EstimateImageNoise(NoisyRamp(sigma, 7));
    std::printf("sigma %.1f: estimated %.2f\n", sigma, est);
    // The low quantile of the blocks reads about 11 % under the sigma (image_noise.h).
    EXPECT_LT(est, sigma);
    EXPECT_GT(est, 0.85 * sigma);
  }
  // 8-bit rounding alone: about 1 / sqrt(12) of a grey level at most.
  EXPECT_LT(EstimateImageNoise(NoisyRamp(0.0, 7)), 0.35);
}

TEST(ImageNoise, TextureOnHalfTheImageLeavesTheEstimate) {
  cv::Mat img = NoisyRamp(3.0, 11);
  cv::Mat texture(img.rows, img.cols / 2, CV_8U);
  cv::RNG rng(5);
  rng.fill(texture, cv::RNG::UNIFORM, 0, 255);  // a texture far stronger than the noise
  texture.copyTo(img(cv::Rect(0, 0, img.cols / 2, img.rows)));
  const double est = EstimateImageNoise(img);
  cv::Mat bgr;
  cv::cvtColor(img, bgr, cv::COLOR_GRAY2BGR);
  EXPECT_NEAR(est, 3.0, 0.4);
  EXPECT_DOUBLE_EQ(EstimateImageNoise(bgr), est);  // BGR: its grey levels
  EXPECT_EQ(EstimateImageNoise(cv::Mat(2, 2, CV_8U, cv::Scalar(9))), 0.0);
}

}  // namespace
}  // namespace stepover::pipeline
