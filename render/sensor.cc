#include "render/sensor.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/image_codecs.h"
#include "render/random.h"
#include "render/simd.h"

namespace stepover::render {
namespace {

constexpr uint64_t kSensorStream = 0x5e5e0;

// The sRGB codes of n values in [0, 1] from Quantiser's tables (below).
template <typename Code>
inline void SrgbCodes(int n, const float* __restrict x, const uint16_t* __restrict base, int buckets, uint32_t first,
                      int shift, const float* __restrict thresholds, Code* __restrict out) {
  for (int i = 0; i < n; ++i) {
    const int32_t b = static_cast<int32_t>(simd::FloatBits(x[i]) >> shift) - static_cast<int32_t>(first);
    const int code = base[b < 0 ? 0 : (b >= buckets ? buckets - 1 : b)];
    out[i] = static_cast<Code>(code + (x[i] >= thresholds[code] ? 1 : 0));
  }
}
STEPOVER_VECTORISE void SrgbCodes8(int n, const float* x, const uint16_t* base, int buckets, uint32_t first, int shift,
                                   const float* thresholds, uint8_t* out) {
  SrgbCodes(n, x, base, buckets, first, shift, thresholds, out);
}
STEPOVER_VECTORISE void SrgbCodes16(int n, const float* x, const uint16_t* base, int buckets, uint32_t first, int shift,
                                    const float* thresholds, uint16_t* out) {
  SrgbCodes(n, x, base, buckets, first, shift, thresholds, out);
}

// Gamma encoding and quantisation to `levels` in one step. sRGB: code k covers the
// linear values whose encoded value rounds to k, [decode((k - 0.5) / levels),
// decode((k + 0.5) / levels)). A table indexed by the float's exponent and top
// mantissa bits (buckets 2^-m of an octave wide, with m = bits - 1 so that no bucket
// holds more than one threshold) gives the code at a bucket's lower end; one comparison
// with the next threshold finishes. Linear: round(x * levels).
class Quantiser {
 public:
  Quantiser(int bits, bool srgb) : levels_(static_cast<float>(std::ldexp(1.0, bits) - 1.0)), srgb_(srgb) {
    if (!srgb) return;
    const int codes = static_cast<int>(levels_);
    // Codes per octave of x are at most levels * 0.44 (at x = 1), so 2^(bits - 1)
    // buckets per octave hold under one code each.
    shift_ = 23 - std::min(23, std::max(0, bits - 1));
    thresholds_.resize(codes + 1);
    for (int k = 0; k < codes; ++k) thresholds_[k] = static_cast<float>(SrgbDecode((k + 0.5) / levels_));
    thresholds_[codes] = INFINITY;
    // Buckets from one wholly below the first threshold up to the one starting at 1.0
    // (values beyond either end take the end's bucket).
    first_ = (simd::FloatBits(thresholds_[0]) >> shift_) - 1;
    const uint32_t last = simd::FloatBits(1.0f) >> shift_;
    base_.resize(last - first_ + 1);
    int code = 0;
    for (uint32_t b = first_; b <= last; ++b) {
      const float lo = simd::BitsFloat(b << shift_), hi = simd::BitsFloat((b + 1) << shift_);
      while (code < codes && thresholds_[code] <= lo) ++code;
      base_[b - first_] = static_cast<uint16_t>(code);
      CV_Assert(code == codes || thresholds_[code + 1] >= hi);  // at most one threshold inside
    }
  }

  // Codes of n values in [0, 1].
  void operator()(int n, const float* x, uint8_t* out) const {
    if (!srgb_) return Linear(n, x, out);
    SrgbCodes8(n, x, base_.data(), static_cast<int>(base_.size()), first_, shift_, thresholds_.data(), out);
  }
  void operator()(int n, const float* x, uint16_t* out) const {
    if (!srgb_) return Linear(n, x, out);
    SrgbCodes16(n, x, base_.data(), static_cast<int>(base_.size()), first_, shift_, thresholds_.data(), out);
  }

 private:
  template <typename Code>
  void Linear(int n, const float* x, Code* out) const {
    for (int i = 0; i < n; ++i) out[i] = static_cast<Code>(static_cast<int>(x[i] * levels_ + 0.5f));
  }
  float levels_;
  bool srgb_;
  int shift_ = 0;
  uint32_t first_ = 0;
  std::vector<float> thresholds_;  // thresholds_[k]: the lowest linear value of code k + 1
  std::vector<uint16_t> base_;     // per bucket: the code at its lower end
};

// n standard normals into g: Box-Muller on pairs of uniforms hashed from (key, pair).
STEPOVER_VECTORISE void Normals(uint32_t key, int n, float* __restrict g) {
  const int pairs = n / 2;
  for (int p = 0; p < pairs; ++p) {
    const float u1 = UnitFloatOpen(Hash32(key, 2 * p)), u2 = UnitFloat(Hash32(key, 2 * p + 1));
    const float r = std::sqrt(-2.0f * simd::Log(u1));
    float c, s;
    simd::CosSin2Pi(u2, &c, &s);
    g[2 * p] = r * c;
    g[2 * p + 1] = r * s;
  }
  if (n % 2) {
    const float u1 = UnitFloatOpen(Hash32(key, 2 * pairs)), u2 = UnitFloat(Hash32(key, 2 * pairs + 1));
    float c, s;
    simd::CosSin2Pi(u2, &c, &s);
    g[n - 1] = std::sqrt(-2.0f * simd::Log(u1)) * c;
  }
}

// The signal after exposure and saturation, plus shot and read noise (variance
// sig / full_well + read^2, one normal g each), clamped to [0, 1].
STEPOVER_VECTORISE void Expose(int n, const float* __restrict radiance, float gain, float inv_full_well,
                               float read_var, const float* __restrict g, float* __restrict out) {
  for (int i = 0; i < n; ++i) {
    const float sig = simd::Clamp(radiance[i] * gain, 0.0f, 1.0f);  // saturation at full well
    out[i] = simd::Clamp(sig + std::sqrt(sig * inv_full_well + read_var) * g[i], 0.0f, 1.0f);
  }
}

}  // namespace

double SrgbEncode(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
}

double SrgbDecode(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x <= 0.04045 ? x / 12.92 : std::pow((x + 0.055) / 1.055, 2.4);
}

double SensorNoiseVariance(const SensorSpec& s, double signal) {
  const double levels = std::ldexp(1.0, s.bit_depth) - 1.0;
  const double shot = s.full_well > 0 ? std::max(0.0, signal) / s.full_well : 0.0;
  const double read = s.read_sigma / levels;
  return shot + read * read;
}

cv::Mat ApplySensor(const cv::Mat& radiance, const SensorSpec& s, uint64_t seed, int eye, const SensorOptions& opt) {
  opt.Check();
  CV_Assert(radiance.type() == CV_32FC3);
  // Optical blur on the radiance (before anything saturates, as a lens would).
  cv::Mat lin = radiance;
  if (s.blur_sigma > 0) cv::GaussianBlur(radiance, lin, cv::Size(0, 0), s.blur_sigma, s.blur_sigma, cv::BORDER_REFLECT);
  const float gain = static_cast<float>(s.exposure * (eye == 1 ? s.right_gain : 1.0));
  const int bits = std::clamp(s.bit_depth, 1, 16);
  const double levels = std::ldexp(1.0, bits) - 1.0;
  const float read_sigma = static_cast<float>(s.read_sigma / levels);
  const float inv_full_well = s.full_well > 0 ? static_cast<float>(1.0 / s.full_well) : 0.0f;
  const bool srgb = s.gamma != "linear";
  cv::Mat out(lin.rows, lin.cols, opt.quantise ? (bits <= 8 ? CV_8UC3 : CV_16UC3) : CV_32FC3);
  const Quantiser quantise(bits, srgb);
  const uint32_t key = Key32(seed, kSensorStream + eye);
  tbb::parallel_for(tbb::blocked_range<int>(0, lin.rows, 4), [&](const tbb::blocked_range<int>& r) {
    const int n = 3 * lin.cols;  // a row's channels, BGR interleaved
    thread_local std::vector<float> g, v;
    g.resize(n), v.resize(n);
    for (int y = r.begin(); y != r.end(); ++y) {
      if (opt.noise) {
        Normals(Hash32(key, static_cast<uint32_t>(y)), n, g.data());
        Expose(n, lin.ptr<float>(y), gain, inv_full_well, read_sigma * read_sigma, g.data(), v.data());
      } else {
        std::fill(g.begin(), g.end(), 0.0f);
        Expose(n, lin.ptr<float>(y), gain, 0.0f, 0.0f, g.data(), v.data());
      }
      if (!opt.quantise) {
        float* o = out.ptr<float>(y);
        for (int i = 0; i < n; ++i) o[i] = srgb ? static_cast<float>(SrgbEncode(v[i])) : v[i];
      } else if (bits <= 8) {
        quantise(n, v.data(), out.ptr<uint8_t>(y));
      } else {
        quantise(n, v.data(), out.ptr<uint16_t>(y));
      }
    }
  });
  if (!opt.quantise || s.jpeg_quality <= 0) return out;
  // JPEG round trip; libjpeg is 8-bit, so a deeper image goes through 8 bits and back.
  cv::Mat eight = out;
  if (bits != 8) out.convertTo(eight, CV_8UC3, 255.0 / levels);
  // libjpeg directly, byte for byte as cv::imencode / cv::imdecode did (core/image_codecs.h).
  const std::vector<unsigned char> buf = EncodeJpeg(eight, std::clamp(s.jpeg_quality, 1, 100));
  cv::Mat decoded = DecodeJpeg(buf.data(), buf.size(), true, "the sensor's JPEG round trip");
  if (bits == 8) return decoded;
  cv::Mat back;
  decoded.convertTo(back, bits <= 8 ? CV_8UC3 : CV_16UC3, levels / 255.0);
  return back;
}

}  // namespace stepover::render
