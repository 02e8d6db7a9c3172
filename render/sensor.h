#pragma once
// The camera sensor of the contract, in its order: optical blur (Gaussian,
// `blur_sigma` px) on the radiance; times `exposure` (and `right_gain` for the
// right eye); saturation at 1.0; shot noise; read noise; clamp to [0, 1]; gamma
// encoding; quantisation to `bit_depth`; optional JPEG round trip.
//
// Noise model (linear domain, signal s in [0, 1] after saturation):
//   shot noise: the well holds N = s * full_well electrons; Poisson(N) is drawn in
//     the Gaussian approximation N + sqrt(N) * g, i.e. variance s / full_well;
//   read noise: Gaussian with sigma = read_sigma / (2^bit_depth - 1), i.e.
//     `read_sigma` grey levels of the output at full scale.
// Both are independent Gaussians, so they are drawn as one normal per channel with
// the summed variance (the same distribution, half the random draws).
// So var(noisy - clean) = s / full_well + (read_sigma / (2^b - 1))^2 before
// clamping, gamma and quantisation (SensorNoiseVariance). Each eye has its own
// stream keyed by (seed, eye, x, y, channel): byte-identical for any thread count.
#include <cstdint>

#include <opencv2/core.hpp>

#include "render/scene.h"

namespace stepover::render {

struct SensorOptions {
  bool noise = true;     // false: the clean chain (no shot or read noise), for tests
  bool quantise = true;  // false: return CV_32FC3 values in [0, 1] after gamma (no quantisation, no JPEG)
  void Check() const {}  // every combination is valid (the sensor's numbers are the scene's, SensorSpec)
};

// `radiance`: CV_32FC3 BGR linear. Returns CV_8UC3 (bit_depth 8) or CV_16UC3
// (9..16, values 0 .. 2^bit_depth - 1), BGR; or CV_32FC3 when !quantise.
// `eye`: 0 left, 1 right (right_gain applies to eye 1).
cv::Mat ApplySensor(const cv::Mat& radiance, const SensorSpec& sensor, uint64_t seed, int eye,
                    const SensorOptions& options = {});

// Variance of the noise added to a linear signal s (after exposure and saturation).
double SensorNoiseVariance(const SensorSpec& sensor, double s);

// sRGB transfer function (IEC 61966-2-1) and its inverse, on [0, 1].
double SrgbEncode(double linear);
double SrgbDecode(double encoded);

}  // namespace stepover::render
