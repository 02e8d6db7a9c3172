// libFuzzer target: runs.json (eval/metrics.h RunsFromJson, what `stepover check` reads
// beside summary.json) must give a run table or an InputError; a table read must write
// (runs.csv, runs.json) and read back, and its statistics must compute.
#include <cstddef>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json.h"
#include "eval/check.h"
#include "eval/metrics.h"
#include "fuzz/fuzz_util.h"
#include "render/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace stepover;
  eval::RunTable t;
  try {
    t = eval::RunsFromJson(ParseJsonText(fuzz::AsString(data, size), "runs.json"), "runs.json");
  } catch (const InputError&) {
    return 0;
  }
  eval::RunsCsv(t);
  const std::string again = eval::RunsJson(t).dump(1);
  try {
    const eval::RunTable back = eval::RunsFromJson(ParseJsonText(again, "again.json"), "again.json");
    STEPOVER_FUZZ_EXPECT(back.runs.size() == t.runs.size());
  } catch (const InputError& e) {
    std::fprintf(stderr, "runs.json written from a table read does not read back: %s\n", e.what());
    std::abort();
  }
  std::vector<const eval::RunRecord*> all;
  for (const auto& r : t.runs) all.push_back(&r);
  eval::ToJson(eval::ComputeStats(all));
  static const std::vector<eval::Bound> bounds = eval::ParseBounds(nlohmann::json::parse(R"({"bounds": [
      {"method": "robust", "metric": "abs_error_mm.p95", "axis": "height", "max": 2.0, "where": {"sensor.noise.read_sigma": [0, 2]}},
      {"metric": "detection_rate", "min": 0.5, "where": {"lighting": ["dim", "low_sun"]}},
      {"metric": "unsafe_rate", "max": 0.0}]})"),
                                                                    "bounds.json");
  for (const eval::BoundResult& r : eval::CheckBounds(t, bounds)) r.Line();
  return 0;
}
