#include "render/textures.h"

#include <algorithm>
#include <cmath>

#include "render/random.h"

namespace stepover::render {
namespace {

inline double Fade(double t) { return t * t * t * (t * (t * 6 - 15) + 10); }
inline double Lerp(double a, double b, double t) { return a + (b - a) * t; }
// One mix per lattice point (textures are evaluated for every sample, so this is hot):
// the two coordinates are spread by odd 64-bit constants, then mixed with the seed.
inline uint64_t Lattice(uint64_t seed, int64_t i, int64_t j) {
  return Mix64(seed ^ (static_cast<uint64_t>(i) * 0x9e3779b97f4a7c15ull + static_cast<uint64_t>(j) * 0xc2b2ae3d27d4eb4full));
}
inline double Unit(uint64_t h) { return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0); }
inline double Fract(double x) { return x - std::floor(x); }

}  // namespace

double ValueNoise(uint64_t seed, double x, double y) {
  const double fx = std::floor(x), fy = std::floor(y);
  const int64_t i = static_cast<int64_t>(fx), j = static_cast<int64_t>(fy);
  const double tx = Fade(x - fx), ty = Fade(y - fy);
  const double a = Unit(Lattice(seed, i, j)), b = Unit(Lattice(seed, i + 1, j));
  const double c = Unit(Lattice(seed, i, j + 1)), d = Unit(Lattice(seed, i + 1, j + 1));
  return Lerp(Lerp(a, b, tx), Lerp(c, d, tx), ty);
}

double GradientNoise(uint64_t seed, double x, double y) {
  const double fx = std::floor(x), fy = std::floor(y);
  const int64_t i = static_cast<int64_t>(fx), j = static_cast<int64_t>(fy);
  const double rx = x - fx, ry = y - fy;
  // Perlin's trick: gradients from a fixed set of 16 unit directions picked by the
  // lattice hash (no trigonometry per lookup).
  static const double kGrad[16][2] = {
      {1.0, 0.0}, {0.92388, 0.38268}, {0.70711, 0.70711}, {0.38268, 0.92388}, {0.0, 1.0}, {-0.38268, 0.92388},
      {-0.70711, 0.70711}, {-0.92388, 0.38268}, {-1.0, 0.0}, {-0.92388, -0.38268}, {-0.70711, -0.70711},
      {-0.38268, -0.92388}, {0.0, -1.0}, {0.38268, -0.92388}, {0.70711, -0.70711}, {0.92388, -0.38268}};
  auto grad = [&](int64_t a, int64_t b, double dx, double dy) {
    const double* g = kGrad[Lattice(seed, a, b) >> 60];
    return g[0] * dx + g[1] * dy;
  };
  const double n00 = grad(i, j, rx, ry), n10 = grad(i + 1, j, rx - 1, ry);
  const double n01 = grad(i, j + 1, rx, ry - 1), n11 = grad(i + 1, j + 1, rx - 1, ry - 1);
  const double tx = Fade(rx), ty = Fade(ry);
  // sqrt(2) brings the 2-D range to about [-1, 1].
  return 1.41421356 * Lerp(Lerp(n00, n10, tx), Lerp(n01, n11, tx), ty);
}

double CheckerPattern(double u, double v) {
  // One period holds two squares each way.
  const int64_t a = static_cast<int64_t>(std::floor(2.0 * u)), b = static_cast<int64_t>(std::floor(2.0 * v));
  return ((a + b) & 1) ? 1.0 : 0.0;
}

double BandWeight(double period, double fp) {
  if (fp <= 0) return 1.0;
  const double t = std::clamp((period / fp - 2.0) / 2.0, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

double NoisePattern(uint64_t seed, double u, double v, double fp) {
  // Carpet: fBm of gradient noise over 5 octaves (blotches down to fibres), plus a
  // fine value-noise speckle one octave above the finest, like tufts of pile. Each
  // octave fades to its mean when the pixel footprint cannot resolve it; the
  // normalisation keeps the unfiltered amplitudes, so filtering lowers only the detail.
  double sum = 0, amp = 0.5, freq = 1.0, norm = 0;
  for (int o = 0; o < 5; ++o) {
    const double wgt = BandWeight(1.0 / freq, fp);
    if (wgt > 0) sum += wgt * amp * GradientNoise(HashCombine(seed, o), u * freq, v * freq);
    norm += amp;
    amp *= 0.6;
    freq *= 2.03;  // not exactly 2: octaves do not line up on the lattice
  }
  const double fbm = 0.5 + 0.5 * sum / norm;  // about [0, 1]
  const double ws = BandWeight(1.0 / 64.0, fp);
  const double speckle = ws > 0 ? 0.5 + ws * (ValueNoise(HashCombine(seed, 99), u * 64.0, v * 64.0) - 0.5) : 0.5;
  return std::clamp(0.75 * fbm + 0.25 * speckle + 0.0, 0.0, 1.0);
}

double TilesPattern(uint64_t seed, double u, double v, double fp) {
  // Square tiles of one period with grout lines 4 % of the period wide; each tile
  // gets its own brightness and a faint mottling so that tiles are not identical.
  const double grout = 0.04;
  const double fu = Fract(u), fv = Fract(v);
  const bool in_grout = fu < grout / 2 || fu > 1 - grout / 2 || fv < grout / 2 || fv > 1 - grout / 2;
  if (in_grout) return 0.1;
  const int64_t i = static_cast<int64_t>(std::floor(u)), j = static_cast<int64_t>(std::floor(v));
  const double tile = 0.75 + 0.2 * Unit(Lattice(seed, i, j));
  const double wm = BandWeight(1.0 / 8.0, fp);
  const double mottle = wm > 0 ? wm * 0.05 * GradientNoise(HashCombine(seed, 7), 8.0 * u, 8.0 * v) : 0.0;
  return std::clamp(tile + mottle, 0.0, 1.0);
}

double WoodPattern(uint64_t seed, double u, double v, double fp) {
  // A plank floor: planks one period wide across v, laid along u, ends staggered
  // every 6 periods, thin dark joints. Each plank is cut from its own log: growth
  // rings are the distance from a log axis parallel to u (centre offset across and
  // below the plank's face), wobbled by low-frequency noise; grain is noise
  // stretched 40:1 along u; each plank gets its own tone.
  const double joint = 0.015;  // joint width, in periods
  const int64_t row = static_cast<int64_t>(std::floor(v));
  const double stagger = Unit(Lattice(seed, row, 77)) * 6.0;
  const double along = (u + stagger) / 6.0;
  const int64_t piece = static_cast<int64_t>(std::floor(along));
  const double fv = v - std::floor(v), fu = (along - std::floor(along)) * 6.0;
  if (fv < joint || fv > 1 - joint || fu < joint || fu > 6 - joint) return 0.15;
  const uint64_t plank = Lattice(HashCombine(seed, 5), row, piece);
  const double centre = Unit(plank) * 1.6 - 0.3, depth = 0.3 + 1.2 * Unit(Mix64(plank));
  const double wobble = 0.04 * GradientNoise(HashCombine(seed, plank), 0.7 * u, 3.0 * v);
  const double r = std::hypot(fv - centre + wobble, depth) * 7.0;  // ~7 rings per period
  const double ring = 0.5 + 0.5 * std::cos(6.283185307179586 * r);
  const double late = std::pow(ring, 4.0);  // thin dark latewood, wide earlywood
  const double wg = BandWeight(1.0 / 25.0, fp);  // the grain's fine direction
  const double grain = wg > 0 ? 0.5 + wg * 0.5 * GradientNoise(HashCombine(seed, 2), 0.6 * u, 25.0 * v) : 0.5;
  const double tone = 0.8 + 0.2 * Unit(Mix64(plank + 1));
  return std::clamp(tone * (0.9 - 0.35 * late) + 0.2 * (grain - 0.5), 0.0, 1.0);
}

cv::Vec3d EvaluateTexture(const Texture& tex, uint64_t seed, double u, double v, double footprint) {
  if (tex.type == Texture::Type::kNone) return {1.0, 1.0, 1.0};
  // Rotate the pattern in its surface, then measure in periods.
  const double r = Deg2Rad(tex.rotation), c = std::cos(r), s = std::sin(r);
  const double scale = tex.scale > 0 ? tex.scale : 1.0;
  const double pu = (c * u + s * v) / scale, pv = (-s * u + c * v) / scale;
  const double fp = footprint / scale;  // the pixel footprint in periods
  double p = 0.5;
  switch (tex.type) {
    case Texture::Type::kChecker: p = CheckerPattern(pu, pv); break;
    case Texture::Type::kNoise: p = NoisePattern(seed, pu, pv, fp); break;
    case Texture::Type::kTiles: p = TilesPattern(seed, pu, pv, fp); break;
    case Texture::Type::kWood: p = WoodPattern(seed, pu, pv, fp); break;
    case Texture::Type::kImage: {
      if (tex.image.empty()) return {1.0, 1.0, 1.0};
      // The image spans one period along u and keeps its aspect ratio along v; tiled.
      const int w = tex.image.cols, h = tex.image.rows;
      const double x = Fract(pu) * w - 0.5, y = Fract(pv * w / h) * h - 0.5;
      const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
      const double ax = x - x0, ay = y - y0;
      auto at = [&](int xx, int yy) {
        xx = ((xx % w) + w) % w, yy = ((yy % h) + h) % h;
        const cv::Vec3f& q = tex.image.at<cv::Vec3f>(yy, xx);
        return cv::Vec3d(q[0], q[1], q[2]);
      };
      return (1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x0 + 1, y0)) +
             ay * ((1 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1));
    }
    case Texture::Type::kNone: break;
  }
  const double f = 1.0 + tex.contrast * (p - 0.5);
  return {f, f, f};
}

}  // namespace stepover::render
