#pragma once
// The sensor noise of an image, estimated from the image alone: Immerkaer's estimator
// (J. Immerkaer, "Fast noise variance estimation", CVIU 64(2), 1996) per block, and a low
// quantile of the blocks. The Laplacian-difference mask N = [1 -2 1; -2 4 -2; 1 -2 1]
// cancels a locally planar image, so over a smooth block
// sigma = sqrt(pi / 2) / 6 * mean |I * N| is the noise's standard deviation; texture and
// edges only add to it, and the smoothest blocks (the low quantile) are left with the
// noise. On grey levels of the 8-bit image (after the camera's gamma, as the matchers see
// it): grey levels, 1-sigma. On pure Gaussian noise the 10 % quantile of 16 x 16 blocks
// reads about 11 % low (tests/pipeline/stereo/image_noise_test.cc); robust_method.cc
// reports it with the SGBM stage ("image_noise").
#include <opencv2/core.hpp>

namespace stepover::pipeline {

struct ImageNoiseOptions {
  int block = 16;         // block side (px)
  double quantile = 0.1;  // of the blocks' estimates
};

// `image`: 8-bit grey or BGR. 0 for an image smaller than 3 x 3 pixels.
double EstimateImageNoise(const cv::Mat& image, const ImageNoiseOptions& options = {});

}  // namespace stepover::pipeline
