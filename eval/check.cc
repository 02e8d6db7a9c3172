#include "eval/check.h"

#include <algorithm>

#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json.h"

namespace stepover::eval {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

const std::set<std::string> kErrorMetrics = {"abs_error_mm.mean",  "abs_error_mm.p95",  "abs_error_mm.max",
                                             "rel_error_pct.mean", "rel_error_pct.p95", "rel_error_pct.max",
                                             "sigma_coverage.1",   "sigma_coverage.2",  "sigma_coverage.3"};
const std::set<std::string> kRateMetrics = {"detection_rate", "decision_accuracy", "unsafe_rate"};

std::string Num(double v) {
  if (!std::isfinite(v)) return "n/a";
  std::ostringstream ss;
  ss.precision(4);
  ss << v;
  return ss.str();
}

json LookupRunKey(const RunRecord& r, const RunTable& t, const std::string& key) {
  json v = r.Lookup(key);
  if (v.is_null() && t.base_keys.is_object() && t.base_keys.contains(key)) v = t.base_keys[key];
  return v;
}

bool Matches(const RunRecord& r, const RunTable& t, const json& where) {
  for (auto it = where.begin(); it != where.end(); ++it) {
    const json v = LookupRunKey(r, t, it.key());
    const json& sel = it.value();
    if (sel.is_string()) {
      if (!(v.is_string() && v.get<std::string>() == sel.get<std::string>())) return false;
    } else if (sel.is_array() && !sel.empty() && sel[0].is_string()) {  // any of these strings
      if (!v.is_string() || std::find(sel.begin(), sel.end(), v) == sel.end()) return false;
    } else {
      if (!v.is_number()) return false;
      const double x = v.get<double>();
      if (x < sel[0].get<double>() || x > sel[1].get<double>()) return false;
    }
  }
  return true;
}

}  // namespace

std::string Bound::Describe() const {
  std::string s = (method.empty() ? std::string("all methods") : method) + " " + metric;
  if (!axis.empty()) s += "[" + axis + "]";
  if (!where.empty()) s += " where " + where.dump();
  return s;
}

std::string BoundResult::Line() const {
  std::ostringstream ss;
  ss << (ok ? "ok     " : bound.gap.empty() ? "BROKEN " : "GAP    ") << bound.Describe() << ": " << Num(value) << " (limit ";
  if (bound.has_max) ss << "<= " << Num(bound.max);
  if (bound.has_max && bound.has_min) ss << ", ";
  if (bound.has_min) ss << ">= " << Num(bound.min);
  ss << "; n = " << n << (n == 0 ? ", no run matches" : "");
  if (std::isfinite(interval.lo)) ss << "; 95 % interval " << Num(interval.lo) << "-" << Num(interval.hi);
  ss << ")";
  if (!bound.gap.empty()) ss << (ok ? " [gap closed, it was: " : " [known gap: ") << bound.gap << "]";
  return ss.str();
}

std::vector<Bound> ParseBounds(const json& j, const std::string& file) {
  if (!j.is_object() || !j.contains("bounds") || !j["bounds"].is_array())
    throw InputError(file, "bounds", "a list of bounds");
  for (auto it = j.begin(); it != j.end(); ++it)
    if (it.key() != "bounds" && it.key() != "description")
      throw InputError(file, it.key(), "bounds or description (unknown key)");
  std::vector<Bound> out;
  static const std::set<std::string> kKeys = {"method", "metric", "axis", "min", "max", "where", "note", "gap"};
  for (size_t i = 0; i < j["bounds"].size(); ++i) {
    const json& b = j["bounds"][i];
    const std::string key = "bounds[" + std::to_string(i) + "]";
    if (!b.is_object()) throw InputError(file, key, "an object with metric and min or max");
    for (auto it = b.begin(); it != b.end(); ++it)
      if (!kKeys.count(it.key()))
        throw InputError(file, key + "." + it.key(), "one of method, metric, axis, min, max, where, note, gap (unknown key)");
    Bound bound;
    if (b.contains("method")) {
      if (!b["method"].is_string() || b["method"].get<std::string>().empty())
        throw InputError(file, key + ".method", "a method name such as paper or robust");
      bound.method = b["method"].get<std::string>();
    }
    if (b.contains("gap")) {
      if (!b["gap"].is_string() || b["gap"].get<std::string>().empty())
        throw InputError(file, key + ".gap", "a non-empty text: the goal's measured gap");
      bound.gap = b["gap"].get<std::string>();
    }
    if (!b.contains("metric") || !b["metric"].is_string())
      throw InputError(file, key + ".metric", "one of abs_error_mm.mean|p95|max, rel_error_pct.mean|p95|max, sigma_coverage.1|2|3, detection_rate, decision_accuracy, unsafe_rate");
    bound.metric = b["metric"].get<std::string>();
    const bool error_metric = kErrorMetrics.count(bound.metric) > 0;
    if (!error_metric && !kRateMetrics.count(bound.metric))
      throw InputError(file, key + ".metric", "one of abs_error_mm.mean|p95|max, rel_error_pct.mean|p95|max, sigma_coverage.1|2|3, detection_rate, decision_accuracy, unsafe_rate");
    if (error_metric) {
      if (!b.contains("axis") || !b["axis"].is_string())
        throw InputError(file, key + ".axis", "length, width, height or all (required for " + bound.metric + ")");
      bound.axis = b["axis"].get<std::string>();
      if (bound.axis != "length" && bound.axis != "width" && bound.axis != "height" && bound.axis != "all")
        throw InputError(file, key + ".axis", "length, width, height or all");
    } else if (b.contains("axis")) {
      throw InputError(file, key + ".axis", "no axis for " + bound.metric);
    }
    for (const char* lim : {"min", "max"}) {
      if (!b.contains(lim)) continue;
      if (!b[lim].is_number() || !std::isfinite(b[lim].get<double>()))
        throw InputError(file, key + "." + lim, "a finite number");
    }
    bound.has_min = b.contains("min");
    bound.has_max = b.contains("max");
    if (!bound.has_min && !bound.has_max) throw InputError(file, key, "a min or a max");
    if (bound.has_min) bound.min = b["min"].get<double>();
    if (bound.has_max) bound.max = b["max"].get<double>();
    if (b.contains("where")) {
      const json& w = b["where"];
      if (!w.is_object()) throw InputError(file, key + ".where", "an object of key -> [lo, hi], a string or a list of strings");
      for (auto it = w.begin(); it != w.end(); ++it) {
        const json& v = it.value();
        const bool range = v.is_array() && v.size() == 2 && v[0].is_number() && v[1].is_number() &&
                           v[0].get<double>() <= v[1].get<double>();
        bool strings = v.is_array() && !v.empty();
        for (const auto& e : v) strings = strings && e.is_string();
        if (!range && !v.is_string() && !strings)
          throw InputError(file, key + ".where." + it.key(),
                           "[lo, hi] (numbers, lo <= hi), a string, or a list of strings (any of them)");
      }
      bound.where = w;
    }
    out.push_back(bound);
  }
  return out;
}

std::vector<Bound> LoadBounds(const std::string& path) {
  return ParseBounds(ParseJsonText(ReadFile(path), path), path);
}

std::vector<BoundResult> CheckBounds(const RunTable& runs, const std::vector<Bound>& bounds) {
  std::vector<BoundResult> out;
  for (const Bound& b : bounds) {
    std::vector<const RunRecord*> sel;
    for (const auto& r : runs.runs)
      if ((b.method.empty() || r.method == b.method) && Matches(r, runs, b.where)) sel.push_back(&r);
    BoundResult res;
    res.bound = b;
    res.n = static_cast<int>(sel.size());
    const GroupStats s = ComputeStats(sel);
    double v = NAN;
    MetricValue(s, b.metric, b.axis.empty() ? "all" : b.axis, v, &res.interval);
    res.value = v;
    // No run, or a statistic that does not exist (no detection): broken.
    res.ok = res.n > 0 && std::isfinite(v) && (!b.has_max || v <= b.max) && (!b.has_min || v >= b.min);
    out.push_back(res);
  }
  return out;
}

RunTable LoadRunsForSummary(const std::string& summary_path) {
  const json summary = ParseJsonText(ReadFile(summary_path), summary_path);
  if (!summary.is_object() || !summary.contains("overall") || !summary.contains("sweep"))
    throw InputError(summary_path, "overall", "an evaluation summary (the summary.json that stepover eval writes)");
  const fs::path runs = fs::path(summary_path).parent_path() / "runs.json";
  const std::string rp = runs.string();
  if (!fs::exists(runs)) throw InputError(rp, "", "runs.json beside the summary (stepover eval writes both)");
  return RunsFromJson(ParseJsonText(ReadFile(rp), rp), rp);
}

}  // namespace stepover::eval
