#pragma once
// Procedural and image textures (scene.h Texture), all scaled in metres: `scale` is
// the pattern's period. A texture is evaluated at the world hit point expressed in the
// surface's own 2-D coordinates (floor: world X, Y; a box face: its two in-plane box
// axes), so the pattern is fixed to the surface and sharp at any viewing distance.
// Deterministic: pattern randomness comes from a seed (scene seed + object).
//
// The renderer evaluates a texture for a batch of samples at once (EvaluateTextures):
// the patterns are float loops over the batch that the compiler vectorises
// (render/simd.h), with 32-bit lattice hashes. The scalar functions below are the same
// code on a batch of one, for tests and previews.
#include <cstdint>

#include <opencv2/core.hpp>

#include "render/scene.h"

namespace stepover::render {

// The RGB factor the texture multiplies the material colour by at surface coordinates
// (u[i], v[i]) in metres, i < n, into r[i], g[i], b[i]. Procedural patterns produce p in
// [0, 1] and give 1 + contrast * (p - 0.5) (scene.h's modulation depth); `image` gives
// the image's linear RGB (bilinear, tiled with period `scale` along u) and ignores
// `contrast`.
//
// `footprint[i]` (metres) is the side of the surface patch one pixel covers at the hit
// (0 = unfiltered). Procedural detail finer than about two footprints is faded to its
// mean (frequency clamping): it could not be resolved by the sensor, and left in it
// aliases differently in the two eyes, which no real camera does.
void EvaluateTextures(const Texture& texture, uint64_t seed, int n, const float* u, const float* v,
                      const float* footprint, float* r, float* g, float* b);

// One point (a pattern batch of one; coordinates and the modulation in double).
cv::Vec3d EvaluateTexture(const Texture& texture, uint64_t seed, double u, double v, double footprint = 0.0);

// The scalar patterns in [0, 1], for tests and previews. (u, v) in units of the period.
double CheckerPattern(double u, double v);
// `fp`: the pixel footprint in periods (0 = unfiltered), see EvaluateTextures.
double NoisePattern(uint64_t seed, double u, double v, double fp = 0.0);  // multi-octave gradient noise, carpet-like
double TilesPattern(uint64_t seed, double u, double v, double fp = 0.0);  // tiles with grout lines
double WoodPattern(uint64_t seed, double u, double v, double fp = 0.0);   // rings + grain
// Weight of a detail of `period` (in periods) seen through footprint `fp`: 1 when the
// period spans >= 4 footprints, 0 at <= 2 (Nyquist), smooth in between.
double BandWeight(double period, double fp);
// Gradient (Perlin-style) noise in about [-1, 1], value noise in [0, 1].
double GradientNoise(uint64_t seed, double x, double y);
double ValueNoise(uint64_t seed, double x, double y);

}  // namespace stepover::render
