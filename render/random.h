#pragma once
// Counter-based randomness: every random number is a pure function of a tuple
// (seed, eye, x, y, sample, dimension), so a pixel's value does not depend on which
// thread renders it or in what order (byte-identical output for any thread count).
#include <cmath>
#include <cstdint>

namespace stepover::render {

// splitmix64's finaliser: a bijective 64-bit mix with good avalanche.
inline uint64_t Mix64(uint64_t z) {
  z += 0x9e3779b97f4a7c15ull;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

inline uint64_t HashCombine(uint64_t h, uint64_t v) { return Mix64(h ^ Mix64(v)); }

// The 32-bit counterpart for vectorised loops (no 64-bit multiplies): Wellons'
// "lowbias32", a bijective mix with near-ideal avalanche.
inline uint32_t Hash32(uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352du;
  x ^= x >> 15;
  x *= 0x846ca68bu;
  x ^= x >> 16;
  return x;
}
// The d-th random number of the item with key `key` (e.g. a pixel's), a pure function of both.
inline uint32_t Hash32(uint32_t key, uint32_t d) { return Hash32(key ^ Hash32(d * 0x9e3779b9u + 0x632be5abu)); }
// Uniform in [0, 1) with 24 random bits; UnitFloatOpen in (0, 1].
inline float UnitFloat(uint32_t h) { return static_cast<float>(h >> 8) * (1.0f / 16777216.0f); }
inline float UnitFloatOpen(uint32_t h) { return static_cast<float>((h >> 8) + 1) * (1.0f / 16777216.0f); }
// A 32-bit key for the hashes above from a 64-bit seed and a domain (once per image, not per pixel).
inline uint32_t Key32(uint64_t seed, uint64_t domain) { return static_cast<uint32_t>(HashCombine(Mix64(seed), domain) >> 32); }

// A small stream keyed by a tuple: Next() returns successive hashes of (key, counter).
class RandomStream {
 public:
  RandomStream(uint64_t seed, uint64_t a, uint64_t b = 0, uint64_t c = 0, uint64_t d = 0)
      : key_(HashCombine(HashCombine(HashCombine(HashCombine(Mix64(seed), a), b), c), d)) {}
  // splitmix64's sequence started at the key: one mix per number.
  uint64_t NextU64() { return Mix64(key_ + (++counter_) * 0x9e3779b97f4a7c15ull); }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(NextU64() >> 11) * (1.0 / 9007199254740992.0); }
  // Standard normal (Box-Muller, one value per pair of uniforms).
  double Normal() {
    const double u1 = 1.0 - Uniform(), u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  // Two independent standard normals from one pair of uniforms (Box-Muller).
  void Normal2(double* g0, double* g1) {
    const double u1 = 1.0 - Uniform(), u2 = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1)), a = 6.283185307179586 * u2;
    *g0 = r * std::cos(a);
    *g1 = r * std::sin(a);
  }

 private:
  uint64_t key_;
  uint64_t counter_ = 0;
};

}  // namespace stepover::render
