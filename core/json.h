#pragma once
// JSON input as every module reads it (scenes, sweeps, bounds, robots, summaries):
// syntax errors and unrepresentable numbers become InputError naming the file and
// the line and column, and a key path such as "boxes[0].yaw" addresses a value.
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace stepover {

// Parses JSON text (InputError naming `file` and the line/column on a syntax error,
// or a number that does not fit a double).
nlohmann::json ParseJsonText(const std::string& text, const std::string& file);

// Sets `path` (e.g. "lights.sun.irradiance", "boxes[0].yaw") in `j` to `value`,
// creating objects on the way. InputError (naming `file`) on a path that cannot
// exist (index past the end, indexing a non-array).
void SetJsonPath(nlohmann::json& j, const std::string& path, const nlohmann::json& value, const std::string& file);

}  // namespace stepover
