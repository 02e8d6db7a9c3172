#pragma once
// Two error channels (STYLE.md): assertions for programmer invariants, and
// InputError for bad user input, which the CLI turns into exit code 2.
#include <stdexcept>
#include <string>

namespace stepover {

// Bad user input: names the file, the key path inside it and what was expected.
// what() is one line: "FILE: KEY: expected EXPECTATION" (parts left out when empty).
class InputError : public std::runtime_error {
 public:
  InputError(std::string file, std::string key, std::string expected);
  const std::string& file() const { return file_; }
  const std::string& key() const { return key_; }
  const std::string& expected() const { return expected_; }

 private:
  std::string file_, key_, expected_;
};

// Programmer invariant; aborts with the location (not for user input).
#define STEPOVER_CHECK(cond)                                                     \
  do {                                                                           \
    if (!(cond)) ::stepover::internal::CheckFailed(#cond, __FILE__, __LINE__);   \
  } while (0)

namespace internal {
[[noreturn]] void CheckFailed(const char* cond, const char* file, int line);
}  // namespace internal

}  // namespace stepover
