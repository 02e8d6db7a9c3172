// The two error channels: InputError's one-line message, and the checks' messages,
// which name the condition and, for the comparison checks, both values.
#include <string>

#include <gtest/gtest.h>

#include "core/error.h"

namespace stepover {
namespace {
namespace error_test {

TEST(InputError, OneLineNamingFileKeyAndExpectation) {
  const InputError e("scene.json", "boxes[0].size", "three positive numbers\n(metres)");
  EXPECT_STREQ(e.what(), "scene.json: boxes[0].size: expected three positive numbers (metres)");
  EXPECT_EQ(InputError("", "", "").what(), std::string("input"));
}

TEST(CheckValue, NumbersBooleansEnumsStrings) {
  enum class Mode { kA, kB };
  EXPECT_EQ(internal::CheckValue(0.1), "0.1");  // shortest exact form, not 0.10000000000000001
  EXPECT_EQ(internal::CheckValue(1.5f), "1.5");
  EXPECT_EQ(internal::CheckValue(-3), "-3");
  EXPECT_EQ(internal::CheckValue(size_t{7}), "7");
  EXPECT_EQ(internal::CheckValue(true), "true");
  EXPECT_EQ(internal::CheckValue(Mode::kB), "1");
  EXPECT_EQ(internal::CheckValue(std::string("hh")), "\"hh\"");
}

TEST(CheckDeathTest, ComparisonsShowBothValues) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const double min_zncc = 1.5;
  EXPECT_DEATH(STEPOVER_CHECK_LT(min_zncc, 1), "check failed: min_zncc < 1 \\(1\\.5 vs\\. 1\\) at .*error_test");
  const int radius = 0;
  EXPECT_DEATH(STEPOVER_CHECK_GE(radius, 1), "radius >= 1 \\(0 vs\\. 1\\)");
  EXPECT_DEATH(STEPOVER_CHECK_GT(radius, radius), "radius > radius \\(0 vs\\. 0\\)");
  EXPECT_DEATH(STEPOVER_CHECK_LE(2.0, 1.0), "2\\.0 <= 1\\.0 \\(2 vs\\. 1\\)");
  EXPECT_DEATH(STEPOVER_CHECK_EQ(radius, 3), "radius == 3 \\(0 vs\\. 3\\)");
  EXPECT_DEATH(STEPOVER_CHECK_NE(radius, 0), "radius != 0 \\(0 vs\\. 0\\)");
  const std::string mode = "fast";
  EXPECT_DEATH(STEPOVER_CHECK_MSG(mode == "sgbm", "mode = " + mode), "mode == \"sgbm\" \\(mode = fast\\)");
  EXPECT_DEATH(STEPOVER_CHECK(radius > 0), "check failed: radius > 0 at ");
}

TEST(Check, PassingChecksEvaluateEachOperandOnce) {
  int calls = 0;
  auto next = [&] { return ++calls; };
  STEPOVER_CHECK_GE(next(), 1);
  STEPOVER_CHECK_LT(0, next());
  EXPECT_EQ(calls, 2);
}

}  // namespace error_test
}  // namespace
}  // namespace stepover
