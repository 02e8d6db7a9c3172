#pragma once
// SHA-256 (FIPS 180-4) for the dataset manifest: small, dependency-free, streaming. On x86
// CPUs with the SHA extensions (SHA-NI) the blocks go through them (6.7x faster on an AMD EPYC); the
// digest is the same either way.
#include <cstddef>
#include <cstdint>
#include <string>

namespace stepover::eval {

class Sha256 {
 public:
  Sha256();
  // use_hardware = false: the portable code even where SHA-NI is available (tests).
  explicit Sha256(bool use_hardware);
  // Whether this CPU has the SHA extensions (and this build can use them).
  static bool HardwareAvailable();
  void Update(const void* data, size_t size);
  void Update(const std::string& bytes) { Update(bytes.data(), bytes.size()); }
  // Lower-case hex digest (64 characters); the object is spent afterwards.
  std::string HexDigest();

 private:
  void Block(const uint8_t* block);
  void Blocks(const uint8_t* blocks, size_t n);
  uint32_t h_[8];
  uint8_t buffer_[64];
  size_t buffered_ = 0;
  uint64_t length_ = 0;  // bytes
  bool hardware_ = false;
};

std::string Sha256Hex(const std::string& bytes);
// Hashes a file in chunks; InputError(path) when unreadable.
std::string Sha256File(const std::string& path);

}  // namespace stepover::eval
