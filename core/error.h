#pragma once
// Two error channels (STYLE.md): assertions for programmer invariants, and
// InputError for bad user input, which the CLI turns into exit code 2.
#include <stdexcept>
#include <string>
#include <type_traits>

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

// The same with a message (a std::string expression, built only on failure) that shows
// what the condition saw, e.g. STEPOVER_CHECK_MSG(mode == "a" || mode == "b", "mode = " + mode).
#define STEPOVER_CHECK_MSG(cond, message)                                                 \
  do {                                                                                    \
    if (!(cond)) ::stepover::internal::CheckFailed(#cond, __FILE__, __LINE__, (message)); \
  } while (0)

// One comparison per check, both values in the message, as COLMAP's CHECK_OPTION_GT:
//   "internal check failed: min_zncc < 1 (1.5 vs. 1) at pipeline/...:12".
// Each operand is evaluated once.
#define STEPOVER_CHECK_EQ(a, b) STEPOVER_CHECK_OP_(==, a, b)
#define STEPOVER_CHECK_NE(a, b) STEPOVER_CHECK_OP_(!=, a, b)
#define STEPOVER_CHECK_GT(a, b) STEPOVER_CHECK_OP_(>, a, b)
#define STEPOVER_CHECK_GE(a, b) STEPOVER_CHECK_OP_(>=, a, b)
#define STEPOVER_CHECK_LT(a, b) STEPOVER_CHECK_OP_(<, a, b)
#define STEPOVER_CHECK_LE(a, b) STEPOVER_CHECK_OP_(<=, a, b)

#define STEPOVER_CHECK_OP_(op, a, b)                                                                    \
  do {                                                                                                  \
    const auto& stepover_check_a_ = (a);                                                                \
    const auto& stepover_check_b_ = (b);                                                                \
    if (!(stepover_check_a_ op stepover_check_b_))                                                      \
      ::stepover::internal::CheckFailed(#a " " #op " " #b, __FILE__, __LINE__,                          \
                                        ::stepover::internal::CheckValue(stepover_check_a_) + " vs. " + \
                                            ::stepover::internal::CheckValue(stepover_check_b_));       \
  } while (0)

namespace internal {
[[noreturn]] void CheckFailed(const char* cond, const char* file, int line);
[[noreturn]] void CheckFailed(const char* cond, const char* file, int line, const std::string& values);

// A checked value as text: numbers in their shortest exact form, booleans, enums as
// their integer, strings as they are.
std::string CheckString(double v);
std::string CheckString(long long v);
std::string CheckString(unsigned long long v);
template <typename T>
std::string CheckValue(const T& v) {
  if constexpr (std::is_same_v<T, bool>) {
    return v ? "true" : "false";
  } else if constexpr (std::is_enum_v<T>) {
    return CheckString(static_cast<long long>(v));
  } else if constexpr (std::is_floating_point_v<T>) {
    return CheckString(static_cast<double>(v));
  } else if constexpr (std::is_integral_v<T> && std::is_signed_v<T>) {
    return CheckString(static_cast<long long>(v));
  } else if constexpr (std::is_integral_v<T>) {
    return CheckString(static_cast<unsigned long long>(v));
  } else if constexpr (std::is_convertible_v<const T&, std::string>) {
    return "\"" + std::string(v) + "\"";
  } else {
    return "(a value)";
  }
}
}  // namespace internal

}  // namespace stepover
