#include "core/json.h"

#include <cstdint>

#include <nlohmann/json.hpp>

#include "core/error.h"

namespace stepover {
using nlohmann::json;

json ParseJsonText(const std::string& text, const std::string& file) {
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    // Byte offset to line:column for the message.
    size_t line = 1, col = 1;
    for (size_t i = 0; i + 1 < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n') ++line, col = 1;
      else ++col;
    }
    throw InputError(file, "line " + std::to_string(line) + " column " + std::to_string(col), "valid JSON");
  } catch (const json::exception& e) {
    // Syntactically fine but not representable, e.g. a number that overflows a double
    // (out_of_range.406): still bad input, never a crash.
    std::string what = e.what();
    if (what.size() > 120) what = what.substr(0, 117) + "...";
    throw InputError(file, "", "JSON whose numbers fit a double (" + what + ")");
  }
}

void SetJsonPath(json& j, const std::string& path, const json& value, const std::string& file) {
  json* cur = &j;
  size_t i = 0;
  std::string walked;
  while (i < path.size()) {
    if (path[i] == '.') {
      ++i;
      continue;
    }
    if (path[i] == '[') {
      const size_t close = path.find(']', i);
      if (close == std::string::npos) throw InputError(file, path, "a key path like boxes[0].yaw (missing ']')");
      const std::string idx_s = path.substr(i + 1, close - i - 1);
      if (idx_s.empty() || idx_s.find_first_not_of("0123456789") != std::string::npos)
        throw InputError(file, path, "a non-negative array index inside [ ]");
      // More than 9 digits is past the end of any scene array (and would overflow stoul).
      const size_t idx = idx_s.size() > 9 ? SIZE_MAX : std::stoul(idx_s);
      walked += "[" + idx_s + "]";
      if (!cur->is_array() || idx >= cur->size())
        throw InputError(file, path, walked + " to exist in the base scene (index past the end or not an array)");
      cur = &(*cur)[idx];
      i = close + 1;
      continue;
    }
    size_t end = path.find_first_of(".[", i);
    if (end == std::string::npos) end = path.size();
    const std::string key = path.substr(i, end - i);
    walked += (walked.empty() ? "" : ".") + key;
    if (cur->is_null()) *cur = json::object();
    if (!cur->is_object()) throw InputError(file, path, walked + "'s parent to be an object");
    cur = &(*cur)[key];
    i = end;
  }
  *cur = value;
}

}  // namespace stepover
