#pragma once
// `stepover check SUMMARY.json --bounds BOUNDS.json` (contract "Bounds file"): error
// bounds over the runs of an evaluation, for CI.
//
// The runs come from runs.json beside SUMMARY.json. A bound's `where` keeps the runs
// whose value of each key (a sweep factor such as "lighting", or a scene path such as
// "sensor.noise.read_sigma", looked up in the run's factors, then the scene keys the
// sweep set, then the base scene) lies in [lo, hi] (numbers) or equals the string.
// A bound that selects no run is broken (a CI gate must not pass vacuously).
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/metrics.h"

namespace stepover::eval {

struct Bound {
  std::string method;   // "" = every method
  std::string metric;   // abs_error_mm.mean|p95|max, rel_error_pct.mean|p95|max, detection_rate, ...
  std::string axis;     // length|width|height|all for the error metrics
  bool has_min = false, has_max = false;
  double min = 0, max = 0;
  nlohmann::json where = nlohmann::json::object();
  // Extension: a goal the methods do not meet yet, and the measured gap ("gap": text). A
  // broken bound with a gap is reported (GAP) and does not fail `check` unless --strict;
  // the limit stays the goal's. One that holds again is reported as closed.
  std::string gap;
  std::string Describe() const;
};

struct BoundResult {
  Bound bound;
  int n = 0;            // runs selected
  double value = NAN;   // the measured metric
  Interval interval;    // its 95 % Wilson interval, where it is a proportion of runs
  bool ok = false;
  bool Fails(bool strict) const { return !ok && (strict || bound.gap.empty()); }
  std::string Line() const;  // "ok     <desc>: value 1.23 <= 2.0 (n = 40)"; GAP for a known gap
};

// Strict parsing; InputError (exit 2) naming the file and the key.
std::vector<Bound> ParseBounds(const nlohmann::json& j, const std::string& file);
std::vector<Bound> LoadBounds(const std::string& path);

std::vector<BoundResult> CheckBounds(const RunTable& runs, const std::vector<Bound>& bounds);

// Reads SUMMARY.json (must be an evaluation summary) and runs.json beside it.
RunTable LoadRunsForSummary(const std::string& summary_path);

}  // namespace stepover::eval
