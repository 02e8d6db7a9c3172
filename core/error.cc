#include "core/error.h"

#include <charconv>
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

void CheckFailed(const char* cond, const char* file, int line, const std::string& values) {
  std::fprintf(stderr, "stepover: internal check failed: %s (%s) at %s:%d\n", cond, values.c_str(), file, line);
  std::abort();
}

std::string CheckString(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest text that reads back as v
  return std::string(buf, r.ptr);
}
std::string CheckString(long long v) { return std::to_string(v); }
std::string CheckString(unsigned long long v) { return std::to_string(v); }
}  // namespace internal
}  // namespace stepover
