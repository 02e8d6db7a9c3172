#include "render/textures.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "render/random.h"
#include "render/simd.h"

namespace stepover::render {
namespace {

using simd::Clamp;
using simd::Floor;

inline uint32_t Seed32(uint64_t seed) { return static_cast<uint32_t>(seed ^ (seed >> 32)); }
inline float Fade(float t) { return t * t * t * (t * (t * 6 - 15) + 10); }
inline float Lerp(float a, float b, float t) { return a + (b - a) * t; }
inline float Smooth(float t) { return t * t * (3 - 2 * t); }
// One hash per lattice point: the two coordinates spread by odd constants, then mixed
// with the seed (Hash32 avalanches every input bit).
inline uint32_t Lattice(uint32_t seed, int32_t i, int32_t j) {
  return Hash32(seed ^ (static_cast<uint32_t>(i) * 0x8da6b343u) ^ (static_cast<uint32_t>(j) * 0xd8163841u));
}

// Perlin's trick: gradients from a fixed set of 16 unit directions picked by the lattice
// hash (no trigonometry per lookup). Direction k's x component's bits, by integer
// arithmetic rather than a table: a vectorised loop cannot index a table (GCC inserts each
// lane's load one at a time) nor branch. Direction k is k 22.5 deg:
// b = 0..4 steps from the nearest of 0 and 180 deg picks |cos| by masks of the constants'
// bits (1, 0.92388f, 0.70711f, 0.38268f, 0), and the sign bit is set where cos < 0 (never on
// the zero). The floats are the table's, bit for bit (tests/render/textures_test.cc).
[[gnu::always_inline]] inline uint32_t GradXBits(uint32_t k) {
  const int32_t a = static_cast<int32_t>(k & 7u);
  const int32_t b = 4 - std::abs(a - 4);  // a for a <= 4, 8 - a above
  const uint32_t m1 = 0u - uint32_t(b == 0), m2 = 0u - uint32_t(b == 1), m3 = 0u - uint32_t(b == 2),
                 m4 = 0u - uint32_t(b == 3);
  const uint32_t magnitude = (m1 & 0x3f800000u) | (m2 & 0x3f6c8366u) | (m3 & 0x3f350529u) | (m4 & 0x3ec3eea2u);
  const uint32_t negative = (uint32_t(a > 4) ^ uint32_t(k >= 8u)) & uint32_t(b != 4);
  return magnitude | (negative << 31);
}
// Its y component: that of direction k - 4 (mod 16)'s x.
[[gnu::always_inline]] inline uint32_t GradYBits(uint32_t k) { return GradXBits((k + 12u) & 15u); }
[[gnu::always_inline]] inline float Grad(uint32_t h, float dx, float dy) {
  return simd::BitsFloat(GradXBits(h >> 28)) * dx + simd::BitsFloat(GradYBits(h >> 28)) * dy;
}

[[gnu::always_inline]] inline float Gradient(uint32_t seed, float x, float y) {
  const float fx = Floor(x), fy = Floor(y);
  const int32_t i = static_cast<int32_t>(fx), j = static_cast<int32_t>(fy);
  const float rx = x - fx, ry = y - fy;
  const float n00 = Grad(Lattice(seed, i, j), rx, ry), n10 = Grad(Lattice(seed, i + 1, j), rx - 1, ry);
  const float n01 = Grad(Lattice(seed, i, j + 1), rx, ry - 1), n11 = Grad(Lattice(seed, i + 1, j + 1), rx - 1, ry - 1);
  const float tx = Fade(rx), ty = Fade(ry);
  // sqrt(2) brings the 2-D range to about [-1, 1].
  return 1.41421356f * Lerp(Lerp(n00, n10, tx), Lerp(n01, n11, tx), ty);
}

inline float Value(uint32_t seed, float x, float y) {
  const float fx = Floor(x), fy = Floor(y);
  const int32_t i = static_cast<int32_t>(fx), j = static_cast<int32_t>(fy);
  const float tx = Fade(x - fx), ty = Fade(y - fy);
  const float a = UnitFloat(Lattice(seed, i, j)), b = UnitFloat(Lattice(seed, i + 1, j));
  const float c = UnitFloat(Lattice(seed, i, j + 1)), d = UnitFloat(Lattice(seed, i + 1, j + 1));
  return Lerp(Lerp(a, b, tx), Lerp(c, d, tx), ty);
}

// BandWeight with the footprint given as its inverse (inf for an unfiltered sample).
inline float Band(float period, float inv_fp) { return Smooth(Clamp((period * inv_fp - 2.0f) * 0.5f, 0.0f, 1.0f)); }

// Whether a detail of `period` has weight anywhere in a batch whose largest inverse
// footprint is `max_inv_fp` (else its octave is skipped for the whole batch).
inline bool Resolved(float period, float max_inv_fp) { return period * max_inv_fp > 2.0f; }

// The batches: pattern values p[i] in [0, 1] at (pu[i], pv[i]) in periods, with inverse
// footprints inv_fp[i] in 1/periods (their largest: max_inv_fp).
struct Batch {
  int n;
  const float *pu, *pv, *inv_fp;
  float max_inv_fp;
};

// Each batch function starts with restrict-qualified copies of the batch's pointers, so
// that the compiler knows the output does not alias them.
#define STEPOVER_BATCH_POINTERS(b)                                                  \
  const int n = (b).n;                                                              \
  const float *__restrict pu = (b).pu, *__restrict pv = (b).pv, *__restrict inv_fp = (b).inv_fp

STEPOVER_VECTORISE void CheckerBatch(const Batch& b, float* __restrict p) {
  const int n = b.n;
  const float *__restrict pu = b.pu, *__restrict pv = b.pv;
  // One period holds two squares each way.
  for (int i = 0; i < n; ++i) {
    const int32_t a = static_cast<int32_t>(Floor(2.0f * pu[i])), c = static_cast<int32_t>(Floor(2.0f * pv[i]));
    p[i] = ((a + c) & 1) ? 1.0f : 0.0f;
  }
}

STEPOVER_VECTORISE void NoiseBatch(uint32_t seed, const Batch& b, float* __restrict p) {
  STEPOVER_BATCH_POINTERS(b);
  // Carpet: fBm of gradient noise over 5 octaves (blotches down to fibres), plus a fine
  // value-noise speckle one octave above the finest, like tufts of pile. Each octave
  // fades to its mean when the pixel footprint cannot resolve it; the normalisation
  // keeps the unfiltered amplitudes, so filtering lowers only the detail.
  for (int i = 0; i < n; ++i) p[i] = 0.0f;
  float amp = 0.5f, freq = 1.0f, norm = 0.0f;
  for (int o = 0; o < 5; ++o) {
    const float period = 1.0f / freq;
    if (Resolved(period, b.max_inv_fp)) {
      const uint32_t so = Hash32(seed, o);
      for (int i = 0; i < n; ++i) p[i] += Band(period, inv_fp[i]) * amp * Gradient(so, pu[i] * freq, pv[i] * freq);
    }
    norm += amp;
    amp *= 0.6f;
    freq *= 2.03f;  // not exactly 2: octaves do not line up on the lattice
  }
  const float k = 0.5f / norm;
  if (Resolved(1.0f / 64, b.max_inv_fp)) {
    const uint32_t ss = Hash32(seed, 99);
    for (int i = 0; i < n; ++i) {
      const float speckle = Band(1.0f / 64, inv_fp[i]) * (Value(ss, pu[i] * 64, pv[i] * 64) - 0.5f);
      p[i] = Clamp(0.75f * (0.5f + k * p[i]) + 0.25f * (0.5f + speckle), 0.0f, 1.0f);
    }
  } else {
    for (int i = 0; i < n; ++i) p[i] = Clamp(0.75f * (0.5f + k * p[i]) + 0.125f, 0.0f, 1.0f);
  }
}

// Square tiles of one period with grout lines 4 % of the period wide; each tile gets its
// own brightness and, kMottled, a faint mottling so that tiles are not identical.
template <bool kMottled>
[[gnu::always_inline]] inline float TileAt(uint32_t seed, uint32_t sm, float u, float v, float inv_fp) {
  const float half = 0.02f;
  const float iu = Floor(u), iv = Floor(v), fu = u - iu, fv = v - iv;
  const bool grout = (fu < half) | (fu > 1 - half) | (fv < half) | (fv > 1 - half);  // | not ||: no branches
  const float tile = 0.75f + 0.2f * UnitFloat(Lattice(seed, static_cast<int32_t>(iu), static_cast<int32_t>(iv)));
  const float mottle = kMottled ? Band(1.0f / 8, inv_fp) * 0.05f * Gradient(sm, 8 * u, 8 * v) : 0.0f;
  return grout ? 0.1f : Clamp(tile + mottle, 0.0f, 1.0f);
}

// A plank floor: planks one period wide across v, laid along u, ends staggered every 6
// periods, thin dark joints. Each plank is cut from its own log: growth rings are the
// distance from a log axis parallel to u (centre offset across and below the plank's
// face), wobbled by low-frequency noise; grain (kGrained) is noise stretched 40:1 along
// u; each plank gets its own tone.
template <bool kGrained>
[[gnu::always_inline]] inline float WoodAt(uint32_t seed, uint32_t s5, uint32_t sg, float u, float v, float inv_fp) {
  const float joint = 0.015f;  // joint width, in periods
  const float rowf = Floor(v);
  const int32_t row = static_cast<int32_t>(rowf);
  const float along = (u + 6.0f * UnitFloat(Lattice(seed, row, 77))) * (1.0f / 6);
  const float piecef = Floor(along);
  const float fv = v - rowf, fu = (along - piecef) * 6;
  const bool in_joint = (fv < joint) | (fv > 1 - joint) | (fu < joint) | (fu > 6 - joint);
  const uint32_t plank = Lattice(s5, row, static_cast<int32_t>(piecef));
  const float centre = UnitFloat(plank) * 1.6f - 0.3f, depth = 0.3f + 1.2f * UnitFloat(Hash32(plank));
  const float wobble = 0.04f * Gradient(seed ^ plank, 0.7f * u, 3.0f * v);
  const float dc = fv - centre + wobble;
  float ring, unused;
  simd::CosSin2Pi(7.0f * std::sqrt(dc * dc + depth * depth), &ring, &unused);  // ~7 rings per period
  ring = 0.5f + 0.5f * ring;
  const float late = (ring * ring) * (ring * ring);  // thin dark latewood, wide earlywood
  const float grain = kGrained ? Band(1.0f / 25, inv_fp) * 0.5f * Gradient(sg, 0.6f * u, 25.0f * v) : 0.0f;
  const float tone = 0.8f + 0.2f * UnitFloat(Hash32(plank + 1));
  return in_joint ? 0.15f : Clamp(tone * (0.9f - 0.35f * late) + 0.2f * grain, 0.0f, 1.0f);
}

// The batches skip the fine detail (one loop or the other) when no sample resolves it.
STEPOVER_VECTORISE void TilesBatch(uint32_t seed, const Batch& b, float* __restrict p) {
  STEPOVER_BATCH_POINTERS(b);
  const uint32_t sm = Hash32(seed, 7);
  if (Resolved(1.0f / 8, b.max_inv_fp)) {
    for (int i = 0; i < n; ++i) p[i] = TileAt<true>(seed, sm, pu[i], pv[i], inv_fp[i]);
  } else {
    for (int i = 0; i < n; ++i) p[i] = TileAt<false>(seed, sm, pu[i], pv[i], inv_fp[i]);
  }
}

STEPOVER_VECTORISE void WoodBatch(uint32_t seed, const Batch& b, float* __restrict p) {
  STEPOVER_BATCH_POINTERS(b);
  const uint32_t s5 = Hash32(seed, 5), sg = Hash32(seed, 2);
  if (Resolved(1.0f / 25, b.max_inv_fp)) {
    for (int i = 0; i < n; ++i) p[i] = WoodAt<true>(seed, s5, sg, pu[i], pv[i], inv_fp[i]);
  } else {
    for (int i = 0; i < n; ++i) p[i] = WoodAt<false>(seed, s5, sg, pu[i], pv[i], inv_fp[i]);
  }
}

// The pattern of a procedural type into p.
void PatternBatch(Texture::Type type, uint32_t seed, const Batch& b, float* p) {
  switch (type) {
    case Texture::Type::kChecker: return CheckerBatch(b, p);
    case Texture::Type::kNoise: return NoiseBatch(seed, b, p);
    case Texture::Type::kTiles: return TilesBatch(seed, b, p);
    case Texture::Type::kWood: return WoodBatch(seed, b, p);
    case Texture::Type::kNone:
    case Texture::Type::kImage: break;
  }
  for (int i = 0; i < b.n; ++i) p[i] = 0.5f;
}

// One pattern value at (u, v) in periods with footprint fp in periods.
double PatternAt(Texture::Type type, uint64_t seed, double u, double v, double fp) {
  const float pu = static_cast<float>(u), pv = static_cast<float>(v);
  const float inv_fp = fp > 0 ? static_cast<float>(1.0 / fp) : INFINITY;
  float p = 0;
  PatternBatch(type, Seed32(seed), Batch{1, &pu, &pv, &inv_fp, inv_fp}, &p);
  return p;
}

// Coordinates in periods, rotated, and inverse footprints (inf: unfiltered), for a batch;
// returns the largest inverse footprint. Coordinates are kept within +-2^24 periods (far
// beyond any scene), so that lattice indices stay well inside int32.
STEPOVER_VECTORISE float PatternCoordinates(int n, float c, float s, float inv_scale, const float* __restrict u,
                                            const float* __restrict v, const float* __restrict footprint,
                                            float* __restrict pu, float* __restrict pv, float* __restrict inv_fp) {
  constexpr float kFar = 16777216.0f;
  // The largest as the largest bit pattern (non-negative floats order as their bits do):
  // an integer max vectorises, a float one would have to keep NaN semantics.
  uint32_t max_bits = 0;
  for (int i = 0; i < n; ++i) {
    pu[i] = Clamp((c * u[i] + s * v[i]) * inv_scale, -kFar, kFar);
    pv[i] = Clamp((-s * u[i] + c * v[i]) * inv_scale, -kFar, kFar);
    inv_fp[i] = footprint[i] > 0 ? 1.0f / (footprint[i] * inv_scale) : INFINITY;
    max_bits = std::max(max_bits, simd::FloatBits(inv_fp[i]));
  }
  return simd::BitsFloat(max_bits);
}

// The procedural patterns' factor: 1 + contrast (p - 0.5), grey.
STEPOVER_VECTORISE void Modulate(int n, float contrast, float* __restrict r, float* __restrict g, float* __restrict b) {
  for (int i = 0; i < n; ++i) r[i] = 1.0f + contrast * (r[i] - 0.5f), g[i] = r[i], b[i] = r[i];
}

// The image texture's linear RGB at (pu, pv) in periods: the image spans one period along
// u and keeps its aspect ratio along v; bilinear, tiled.
cv::Vec3f ImageAt(const cv::Mat& image, double pu, double pv) {
  const int w = image.cols, h = image.rows;
  const double x = (pu - std::floor(pu)) * w - 0.5, y = (pv * w / h - std::floor(pv * w / h)) * h - 0.5;
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const float ax = static_cast<float>(x - x0), ay = static_cast<float>(y - y0);
  auto at = [&](int xx, int yy) -> const cv::Vec3f& { return image.at<cv::Vec3f>(((yy % h) + h) % h, ((xx % w) + w) % w); };
  return (1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x0 + 1, y0)) + ay * ((1 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1));
}

// The pattern's rotation (cos, sin) and 1 / period.
struct Frame {
  double c, s, inv_scale;
  explicit Frame(const Texture& t)
      : c(std::cos(Deg2Rad(t.rotation))), s(std::sin(Deg2Rad(t.rotation))), inv_scale(1.0 / (t.scale > 0 ? t.scale : 1.0)) {}
};

}  // namespace

double ValueNoise(uint64_t seed, double x, double y) {
  return Value(Seed32(seed), static_cast<float>(x), static_cast<float>(y));
}
double GradientNoise(uint64_t seed, double x, double y) {
  return Gradient(Seed32(seed), static_cast<float>(x), static_cast<float>(y));
}
double CheckerPattern(double u, double v) { return PatternAt(Texture::Type::kChecker, 0, u, v, 0); }
double NoisePattern(uint64_t seed, double u, double v, double fp) { return PatternAt(Texture::Type::kNoise, seed, u, v, fp); }
double TilesPattern(uint64_t seed, double u, double v, double fp) { return PatternAt(Texture::Type::kTiles, seed, u, v, fp); }
double WoodPattern(uint64_t seed, double u, double v, double fp) { return PatternAt(Texture::Type::kWood, seed, u, v, fp); }

double BandWeight(double period, double fp) {
  return Band(static_cast<float>(period), fp > 0 ? static_cast<float>(1.0 / fp) : INFINITY);
}

void EvaluateTextures(const Texture& tex, uint64_t seed, int n, const float* u, const float* v, const float* footprint,
                      float* r, float* g, float* b) {
  if (tex.type == Texture::Type::kNone || (tex.type == Texture::Type::kImage && tex.image.empty())) {
    std::fill(r, r + n, 1.0f), std::fill(g, g + n, 1.0f), std::fill(b, b + n, 1.0f);
    return;
  }
  // Rotate the pattern in its surface, then measure in periods.
  const Frame f(tex);
  if (tex.type == Texture::Type::kImage) {
    for (int i = 0; i < n; ++i) {
      const cv::Vec3f q = ImageAt(tex.image, (f.c * u[i] + f.s * v[i]) * f.inv_scale, (-f.s * u[i] + f.c * v[i]) * f.inv_scale);
      r[i] = q[0], g[i] = q[1], b[i] = q[2];
    }
    return;
  }
  thread_local std::vector<float> pu, pv, inv_fp;
  pu.resize(n), pv.resize(n), inv_fp.resize(n);
  const float max_inv_fp = PatternCoordinates(n, float(f.c), float(f.s), float(f.inv_scale), u, v, footprint, pu.data(),
                                              pv.data(), inv_fp.data());
  PatternBatch(tex.type, Seed32(seed), Batch{n, pu.data(), pv.data(), inv_fp.data(), max_inv_fp}, r);
  Modulate(n, static_cast<float>(tex.contrast), r, g, b);
}

cv::Vec3d EvaluateTexture(const Texture& tex, uint64_t seed, double u, double v, double footprint) {
  if (tex.type == Texture::Type::kNone || (tex.type == Texture::Type::kImage && tex.image.empty())) return {1, 1, 1};
  const Frame f(tex);
  const double pu = (f.c * u + f.s * v) * f.inv_scale, pv = (-f.s * u + f.c * v) * f.inv_scale;
  if (tex.type == Texture::Type::kImage) return ImageAt(tex.image, pu, pv);
  const double p = PatternAt(tex.type, seed, pu, pv, footprint * f.inv_scale);
  return cv::Vec3d::all(1.0 + tex.contrast * (p - 0.5));
}

}  // namespace stepover::render
