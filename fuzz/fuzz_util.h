#pragma once
// Helpers of the libFuzzer targets. Readers that take a file name get the input as a
// file: written to this process's scratch folder (made once, reused by every run,
// removed at exit), under the name the reader expects.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace stepover::fuzz {

// The folder, made at the first call and removed at exit.
inline const std::string& ScratchDir() {
  struct Scratch {
    std::string path;
    Scratch() {
      // In memory where there is a tmpfs: the readers' round trips fsync what they write.
      std::error_code ec;
      const std::filesystem::path base =
          std::filesystem::is_directory("/dev/shm", ec) ? std::filesystem::path("/dev/shm") : std::filesystem::temp_directory_path();
      path = (base / "stepover_fuzz_XXXXXX").string();
      if (!::mkdtemp(path.data())) std::abort();
    }
    ~Scratch() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  };
  static const Scratch scratch;
  return scratch.path;
}

// Writes `bytes` to ScratchDir()/name (replacing it) and returns the path.
inline std::string WriteInput(const std::string& bytes, const std::string& name) {
  const std::string path = ScratchDir() + "/" + name;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (!bytes.empty() && std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size()) std::abort();
  std::fclose(f);
  return path;
}

inline std::string AsString(const uint8_t* data, size_t size) { return std::string(reinterpret_cast<const char*>(data), size); }

// A property every accepted input must have: a failure is a bug, reported as a crash.
#define STEPOVER_FUZZ_EXPECT(cond)                                                      \
  do {                                                                                  \
    if (!(cond)) {                                                                      \
      std::fprintf(stderr, "fuzz property failed: %s at %s:%d\n", #cond, __FILE__, __LINE__); \
      std::abort();                                                                     \
    }                                                                                   \
  } while (0)

}  // namespace stepover::fuzz
