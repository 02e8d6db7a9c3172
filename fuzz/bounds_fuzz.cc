// libFuzzer target: a bounds file (eval/check.h ParseBounds), checked against a fixed
// set of runs (CheckBounds: `where` on factors, scene keys and base keys), must give
// results or an InputError.
#include <cstddef>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json.h"
#include "eval/check.h"
#include "fuzz/fuzz_util.h"
#include "render/scene.h"

namespace {
const stepover::eval::RunTable& Runs() {
  static const stepover::eval::RunTable t = stepover::eval::RunsFromJson(nlohmann::json::parse(R"({
    "factor_names": ["lighting", "sensor.noise.read_sigma"],
    "base_keys": {"lights.sun.irradiance": 3.0, "sensor.gamma": "srgb"},
    "runs": [
      {"scene": "s_0", "index": 0, "method": "robust", "factors": {"lighting": "dim", "sensor.noise.read_sigma": 0},
       "keys": {"lights.sun.irradiance": 0.4}, "true": [0.1, 0.05, 0.12], "measured": [0.101, 0.049, 0.118],
       "sigma": [0.001, 0.001, 0.002], "detected": true, "crossable": true, "gt_crossable": true,
       "step_height": 0.14, "step_length": 0.27, "clearance": 0.02},
      {"scene": "s_1", "index": 1, "method": "paper", "factors": {"lighting": "low_sun", "sensor.noise.read_sigma": 4},
       "keys": {}, "true": [0.1, 0.05, 0.12], "measured": [null, null, null], "detected": false,
       "reason": "no obstacle", "gt_crossable": true}]})"),
                                                                     "runs.json");
  return t;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace stepover;
  try {
    const nlohmann::json j = ParseJsonText(fuzz::AsString(data, size), "bounds.json");
    const std::vector<eval::Bound> bounds = eval::ParseBounds(j, "bounds.json");
    for (const eval::BoundResult& r : eval::CheckBounds(Runs(), bounds)) r.Line();
  } catch (const InputError&) {
  }
  return 0;
}
