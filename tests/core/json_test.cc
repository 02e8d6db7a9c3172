// JSON input (core/json.h): syntax errors name the file, line and column; numbers that
// do not fit a double are bad input; key paths set nested and indexed values.
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json.h"

namespace stepover {
namespace {
namespace json_test {
using nlohmann::json;

TEST(ParseJsonText, SyntaxErrorNamesLine) {
  try {
    ParseJsonText("{\n  \"name\": \"x\",\n  oops\n}", "broken.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.json: line 3"), std::string::npos) << e.what();
  }
}

// Found by the fuzzer: a number that overflows a double is nlohmann's out_of_range, not
// a parse_error; it must still be an InputError (exit 2), not std::terminate.
TEST(ParseJsonText, NumberOverflowIsInputError) {
  const std::string text = "{\"seed\": 1e400}";
  try {
    ParseJsonText(text, "huge.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("huge.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("fit a double"), std::string::npos) << e.what();
    EXPECT_LT(std::string(e.what()).size(), 300u);
  }
}

// A path index too long for any array is past the end (it overflowed std::stoul).
TEST(SetJsonPath, HugeIndexIsPastTheEnd) {
  json j = json::parse(R"({"boxes": [{"yaw": 0}]})");
  EXPECT_THROW(SetJsonPath(j, "boxes[99999999999999999999999].yaw", 1.0, "f.json"), InputError);
}

TEST(SetJsonPath, NestedAndIndexed) {
  json j = json::parse(R"({"name": "t", "boxes": [{"size": [0.1, 0.05, 0.12], "position": [0.45, 0.0]}]})");
  SetJsonPath(j, "lights.sun.irradiance", 1.5, "s.json");
  SetJsonPath(j, "boxes[0].yaw", 30.0, "s.json");
  EXPECT_DOUBLE_EQ(j["lights"]["sun"]["irradiance"].get<double>(), 1.5);
  EXPECT_DOUBLE_EQ(j["boxes"][0]["yaw"].get<double>(), 30.0);
  EXPECT_THROW(SetJsonPath(j, "boxes[3].yaw", 1.0, "s.json"), InputError);
  EXPECT_THROW(SetJsonPath(j, "name.x", 1.0, "s.json"), InputError);
}

}  // namespace json_test
}  // namespace
}  // namespace stepover
