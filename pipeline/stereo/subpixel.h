#pragma once
// The sub-pixel kernel of every matcher here: the vertex of the parabola through three
// samples of a correlation curve, at -1, 0 and +1 around its best integer sample.
#include <algorithm>
#include <optional>

namespace stepover::pipeline {

// The vertex's offset from the middle sample, clamped to [-1/2, 1/2], when the three
// samples make a peak: curvature zm - 2 z0 + zp (computed in T, the samples' type)
// below -min_curvature; std::nullopt otherwise (flat, or a trough). The offset itself is
// computed in double (for float samples, rounding it to float gives exactly the float
// computation's result: a double holds more than twice a float's precision).
template <typename T>
std::optional<double> ParabolaPeakOffset(T zm, T z0, T zp, T min_curvature) {
  const T den = zm - T(2) * z0 + zp;
  if (!(den < -min_curvature)) return std::nullopt;
  return std::clamp(0.5 * (zm - zp) / den, -0.5, 0.5);
}

}  // namespace stepover::pipeline
