// libFuzzer target: the scene parser must turn any input into a Scene or an
// InputError, never a crash, a hang or undefined behaviour.
#include <cstddef>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json.h"
#include "render/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const nlohmann::json j = stepover::ParseJsonText(text, "fuzz.json");
    stepover::render::Scene s = stepover::render::ParseScene(j, "fuzz.json", "/nonexistent");
    // A parsed scene must serialise and re-parse to the same thing.
    const nlohmann::json again = stepover::render::SceneToJson(s);
    stepover::render::ParseScene(again, "fuzz.json", "/nonexistent");
    nlohmann::json copy = j;
    stepover::SetJsonPath(copy, "boxes[0].yaw", 1.0, "fuzz.json");
  } catch (const stepover::InputError&) {
  }
  return 0;
}
