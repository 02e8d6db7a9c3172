#include "core/error.h"

#include <cstdio>
#include <cstdlib>

namespace stepover {
namespace {
std::string Compose(const std::string& file, const std::string& key, const std::string& expected) {
  std::string msg = file.empty() ? std::string("input") : file;
  if (!key.empty()) msg += ": " + key;
  if (!expected.empty()) msg += ": expected " + expected;
  // One line, always.
  for (char& c : msg)
    if (c == '\n' || c == '\r') c = ' ';
  return msg;
}
}  // namespace

InputError::InputError(std::string file, std::string key, std::string expected)
    : std::runtime_error(Compose(file, key, expected)),
      file_(std::move(file)),
      key_(std::move(key)),
      expected_(std::move(expected)) {}

namespace internal {
void CheckFailed(const char* cond, const char* file, int line) {
  std::fprintf(stderr, "stepover: internal check failed: %s at %s:%d\n", cond, file, line);
  std::abort();
}
}  // namespace internal
}  // namespace stepover
