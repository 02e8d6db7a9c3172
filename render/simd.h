#pragma once
// Vectorised loops (issue 10): the renderer's hot loops (textures, sensor, ray set-up)
// are plain loops over arrays of floats, written so that the compiler vectorises them.
// STEPOVER_VECTORISE compiles such a function for AVX-512, AVX2 and the x86-64 baseline
// and picks one when the program loads (function multi-versioning). The render library
// builds with -ffp-contract=off, so every version computes the same floats (no fused
// multiply-add in one and not in another): the bytes do not depend on the machine's ISA.
//
// What a vectorised loop may call: the branch-free float helpers below (no libm calls,
// which would keep the loop scalar), integer hashes (render/random.h) and selects.
#include <cstdint>
#include <cstring>

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__clang__)
#define STEPOVER_VECTORISE __attribute__((target_clones("avx512f", "avx2", "default")))
#else
// Clang (the sanitizer and fuzz tree) and other targets: one baseline version.
#define STEPOVER_VECTORISE
#endif

namespace stepover::render::simd {

// The version the STEPOVER_VECTORISE functions run on this machine (benchmarks print it).
inline const char* VectorIsa() {
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__clang__)
  if (__builtin_cpu_supports("avx512f")) return "AVX-512";
  if (__builtin_cpu_supports("avx2")) return "AVX2";
  return "x86-64 baseline (SSE2)";
#else
  return "one baseline version (no multi-versioning)";
#endif
}

inline uint32_t FloatBits(float x) {
  uint32_t u;
  std::memcpy(&u, &x, sizeof u);
  return u;
}
inline float BitsFloat(uint32_t u) {
  float x;
  std::memcpy(&x, &u, sizeof x);
  return x;
}

// floor() for |x| < 2^31 (std::floor is a library call for the baseline ISA).
inline float Floor(float x) {
  const float t = static_cast<float>(static_cast<int32_t>(x));
  return t - (t > x ? 1.0f : 0.0f);
}
inline double Floor(double x) {
  const double t = static_cast<double>(static_cast<int64_t>(x));
  return t - (t > x ? 1.0 : 0.0);
}

inline float Clamp(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }

// Natural logarithm of a positive normal float, to about 1e-7 relative: x = m 2^e with
// m in [sqrt(1/2), sqrt(2)), log m = 2 atanh(s), s = (m - 1) / (m + 1), as a series in s^2.
inline float Log(float x) {
  const uint32_t bits = FloatBits(x);
  // Subtracting the bits of sqrt(1/2) puts m in [sqrt(1/2), sqrt(2)).
  const uint32_t shifted = bits - 0x3f3504f3u;
  const int32_t e = static_cast<int32_t>(shifted) >> 23;
  const float m = BitsFloat((shifted & 0x007fffffu) + 0x3f3504f3u);
  const float s = (m - 1.0f) / (m + 1.0f), s2 = s * s;
  const float series = 2.0f + s2 * (0.6666667f + s2 * (0.4f + s2 * (0.2857143f + s2 * 0.2222222f)));
  return static_cast<float>(e) * 0.69314718f + s * series;
}

// cos(2 pi t) and sin(2 pi t) for any t, to about 2e-7: the quarter turn nearest to t
// is taken out, the rest (within 1/8 turn) goes through Taylor series of degree 10 and 11.
inline void CosSin2Pi(float t, float* c, float* s) {
  const float q = Floor(4.0f * t + 0.5f);  // nearest quarter turn
  const float r = 6.2831853f * (t - 0.25f * q), r2 = r * r;
  const float cr = 1.0f + r2 * (-0.5f + r2 * (1.0f / 24 + r2 * (-1.0f / 720 + r2 * (1.0f / 40320 - r2 * (1.0f / 3628800)))));
  const float sr = r * (1.0f + r2 * (-1.0f / 6 + r2 * (1.0f / 120 + r2 * (-1.0f / 5040 + r2 * (1.0f / 362880 - r2 * (1.0f / 39916800))))));
  const int32_t k = static_cast<int32_t>(q) & 3;  // turn by k quarters
  *c = k == 0 ? cr : (k == 1 ? -sr : (k == 2 ? -cr : sr));
  *s = k == 0 ? sr : (k == 1 ? cr : (k == 2 ? -sr : -cr));
}

}  // namespace stepover::render::simd
