#include "eval/evaluate.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <set>

#include <sys/resource.h>

#include <oneapi/tbb/parallel_for.h>
#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/error.h"
#include "core/progress.h"
#include "eval/dataset.h"
#include "eval/plots.h"
#include "eval/report.h"
#include "pipeline/paper_method.h"
#include "pipeline/robust_method.h"
#include "pipeline/stereo_input.h"
#include "render/stereo_pair.h"

#ifndef STEPOVER_SOURCE_ROOT
#define STEPOVER_SOURCE_ROOT "."
#endif

namespace stepover::eval {
namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// CPU seconds of the whole process (user + system, every thread).
double ProcessCpuSeconds() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// What a batch keeps of a rendered pair: what the methods and the metrics read.
struct Loaded {
  render::StereoPair pair;
  pipeline::StereoInput input;
  RobotSpec robot;
  bool reused = false;
};

}  // namespace

std::vector<Method> MakeMethods(const std::vector<std::string>& names) {
  std::vector<Method> out;
  for (const auto& n : names) {
    if (n == "paper") {
      out.push_back({"paper", [](const pipeline::StereoInput& in, const RobotSpec& robot) {
                       pipeline::PaperOptions o;
                       o.robot = robot;
                       return pipeline::MeasurePaper(in, o);
                     }});
    } else if (n == "robust") {
      out.push_back({"robust", [](const pipeline::StereoInput& in, const RobotSpec& robot) {
                       pipeline::RobustOptions o;
                       o.robot = robot;
                       return pipeline::MeasureRobust(in, o);
                     }});
    } else {
      throw InputError("--methods", n, "paper or robust");
    }
  }
  if (out.empty()) throw InputError("--methods", "", "at least one of paper, robust");
  return out;
}

void EvalOptions::Check() const {
  metrics.Check();
  if (batch < 1) throw InputError("", "batch", "at least 1");
  if (contact_sheet_samples < 0) throw InputError("", "contact_sheet_samples", "0 or more");
}

json EvalTiming::ToJson() const {
  return {{"pairs", pairs},
          {"runs", runs},
          {"threads", threads},
          {"wall_s", wall_ms / 1000.0},
          {"render_wall_s", render_wall_ms / 1000.0},
          {"measure_wall_s", measure_wall_ms / 1000.0},
          {"render_ms_per_pair", pairs > reused ? render_ms_sum / (pairs - reused) : 0.0},
          {"measure_ms_per_run", runs ? measure_ms_sum / runs : 0.0},
          {"pairs_per_s", wall_ms > 0 ? pairs / (wall_ms / 1000.0) : 0.0},
          {"reused_from_dataset", reused},
          {"cpu_s", cpu_s},
          {"render_cpu_s", render_cpu_s},
          {"measure_cpu_s", measure_cpu_s}};
}

std::string LevelLabelOf(const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

std::vector<const RunRecord*> SelectRuns(const RunTable& t, const std::string& method, const std::string& factor,
                                         const std::string& label) {
  std::vector<const RunRecord*> out;
  for (const auto& r : t.runs) {
    if (!method.empty() && r.method != method) continue;
    if (!factor.empty() && LevelLabelOf(r.Lookup(factor)) != label) continue;
    out.push_back(&r);
  }
  return out;
}

EvalResult Evaluate(const Sweep& sweep, const std::vector<Method>& methods, const EvalOptions& options) {
  options.Check();
  const auto t0 = Clock::now();
  const double cpu0 = ProcessCpuSeconds();
  EvalResult result;
  std::vector<int> indices = options.only;
  if (indices.empty())
    for (int i = 0; i < sweep.NumScenes(); ++i) indices.push_back(i);
  const int n = static_cast<int>(indices.size());
  std::vector<SweepItem> items;
  items.reserve(n);
  for (int i : indices) {
    if (i < 0 || i >= sweep.NumScenes()) throw InputError(sweep.file, "", "a scene index below " + std::to_string(sweep.NumScenes()));
    items.push_back(ExpandItem(sweep, i));
    BuildScene(sweep, items.back());  // every scene valid before any work (exit 2 now)
  }
  {
    std::vector<std::pair<std::string, json>> flat;
    json base = sweep.base;
    for (const auto& [k, v] : sweep.fixed) render::SetJsonPath(base, k, v, sweep.file);
    FlattenJson(render::SceneToJson(render::ParseScene(base, sweep.base_file,
                                                       fs::path(sweep.base_file).parent_path().string())),
                "", flat);
    result.table.base_keys = json::object();
    for (const auto& [k, v] : flat) result.table.base_keys[k] = v;
  }
  result.table.factor_names = sweep.FactorNames();

  std::vector<int> sample_items;
  if (options.contact_sheet_samples > 0) {
    // Evenly spaced, offset by one more scene each time so that a grid's fastest
    // factors vary across the sheet too (a plain stride can hit one level only).
    const int k = std::min(n, options.contact_sheet_samples);
    std::set<int> chosen;
    for (int i = 0; i < k; ++i) chosen.insert(static_cast<int>((static_cast<long>(i) * n / k + i) % n));
    for (int i = 0; static_cast<int>(chosen.size()) < k; ++i) chosen.insert(i);
    sample_items.assign(chosen.begin(), chosen.end());
  }
  const bool kitti_dataset = !options.dataset_dir.empty() && fs::exists(fs::path(options.dataset_dir) / "kitti");

  const int m = static_cast<int>(methods.size());
  Progress progress("eval " + sweep.name, static_cast<long>(n) * m, "runs");
  for (int start = 0; start < n; start += options.batch) {
    const int count = std::min(options.batch, n - start);
    // Render (or read back) the batch.
    std::vector<Loaded> loaded(count);
    const auto tr = Clock::now();
    const double cr = ProcessCpuSeconds();
    tbb::parallel_for(0, count, 1, [&](int k) {
      const SweepItem& item = items[start + k];
      Loaded& l = loaded[k];
      const render::Scene scene = BuildScene(sweep, item);
      auto render_pair = [&] {
        render::RenderOptions ro;
        ro.progress = false;
        const auto ts = Clock::now();
        render::StereoPair p = render::RenderStereoPair(scene, ro);
        p.render_ms = MsSince(ts);
        return p;
      };
      if (!options.dataset_dir.empty())
        l.reused = LoadOrAddScene(options.dataset_dir, item, kitti_dataset, render_pair, &l.pair);
      else
        l.pair = render_pair();
      // Keep what the methods and the metrics read.
      l.pair.radiance_left.release(), l.pair.radiance_right.release();
      l.pair.depth_right.release(), l.pair.disp1.release(), l.pair.mask_right.release();
      l.input = pipeline::MakeStereoInput(l.pair.left, l.pair.right, l.pair.calib, item.name);
      // The robot's parameters are the scene's (what robot.json beside a rendered pair
      // holds), never read back from the ground truth.
      l.robot = scene.robot;
    });
    result.timing.render_wall_ms += MsSince(tr);
    result.timing.render_cpu_s += ProcessCpuSeconds() - cr;
    for (const Loaded& l : loaded) {
      if (l.reused) ++result.timing.reused;
      else result.timing.render_ms_sum += l.pair.render_ms;
    }

    // Measure every (pair, method) of the batch.
    std::vector<RunRecord> runs(static_cast<size_t>(count) * m);
    std::vector<cv::Mat> masks(runs.size());
    const auto tm = Clock::now();
    const double cm = ProcessCpuSeconds();
    tbb::parallel_for(0, count * m, 1, [&](int t) {
      const int k = t / m, j = t % m;
      const SweepItem& item = items[start + k];
      const Loaded& l = loaded[k];
      pipeline::Measurement meas;
      const auto ts = Clock::now();
      try {
        meas = methods[j].run(l.input, l.robot);
      } catch (const std::exception& e) {
        // One failing pair must not sink the sweep: it is a miss with the reason.
        meas = pipeline::Measurement();
        meas.reason = std::string("error: ") + e.what();
      }
      const double ms = MsSince(ts);
      meas.method = methods[j].name;
      if (meas.total_ms <= 0) meas.total_ms = ms;
      RunRecord r = MakeRun(l.pair, meas, options.metrics);
      r.scene = item.name;
      r.index = item.index;
      r.factors = item.factors;
      r.keys = item.keys;
      r.render_ms = l.reused ? 0 : l.pair.render_ms;
      runs[t] = std::move(r);
      masks[t] = meas.mask;
      if (options.progress) progress.Add();
    });
    result.timing.measure_wall_ms += MsSince(tm);
    result.timing.measure_cpu_s += ProcessCpuSeconds() - cm;
    for (auto& r : runs) {
      result.timing.measure_ms_sum += r.total_ms;
      result.table.AddRun(std::move(r));
    }

    // Contact-sheet samples of this batch.
    for (int k = 0; k < count; ++k) {
      const int idx = start + k;
      if (std::find(sample_items.begin(), sample_items.end(), idx) == sample_items.end()) continue;
      const SweepItem& item = items[idx];
      ContactSample s;
      s.label = item.name;
      for (const auto& [f, v] : item.factors) s.label += " " + LevelLabelOf(v);
      s.left = loaded[k].input.left.clone();
      s.truth_mask = loaded[k].pair.mask_left == (NearestTrueBox(loaded[k].pair.truth) + 1);
      for (int j = 0; j < m; ++j) s.method_masks.emplace_back(methods[j].name, masks[static_cast<size_t>(k) * m + j]);
      result.samples.push_back(std::move(s));
    }
  }
  progress.Finish();
  result.timing.pairs = n;
  result.timing.runs = n * m;
  result.timing.threads = options.threads;
  result.timing.wall_ms = MsSince(t0);
  result.timing.cpu_s = ProcessCpuSeconds() - cpu0;
  // The manifest changes only when scenes were added (a complete dataset may be read-only).
  if (!options.dataset_dir.empty() && result.timing.reused < n) WriteManifest(options.dataset_dir, sweep, kitti_dataset);
  result.summary = Summarize(sweep, result.table, result.timing, options.threads);
  return result;
}

json Summarize(const Sweep& sweep, const RunTable& table, const EvalTiming& timing, int threads) {
  json s;
  s["sweep"] = sweep.name;
  s["sweep_file"] = sweep.file;
  s["base"] = sweep.base_file;
  s["num_pairs"] = timing.pairs;
  s["num_runs"] = table.runs.size();
  std::vector<std::string> methods;
  for (const auto& r : table.runs)
    if (std::find(methods.begin(), methods.end(), r.method) == methods.end()) methods.push_back(r.method);
  s["methods"] = methods;
  s["environment"] = ToJson(CurrentEnvironment(threads));
  s["timing"] = timing.ToJson();
  s["definitions"] = {
      {"errors", "measured minus true; abs/rel statistics over detected runs; p95 linearly interpolated"},
      {"detection_rate", "runs with an obstacle found / n"},
      {"decision_accuracy", "runs whose crossable verdict equals the truth's / n (a miss is wrong)"},
      {"unsafe_rate", "runs saying crossable where the truth is not, or with step_height < true height + clearance / n"},
      {"sigma_z_budget_mm", "Z^2 sigma_d / (f B) at the obstacle's median true depth, sigma_d = nominal"},
      {"runs", "runs.json (all fields) and runs.csv beside this file"}};
  json overall = json::object(), factors = json::object();
  for (const auto& m : methods) overall[m] = ToJson(ComputeStats(SelectRuns(table, m)));
  s["overall"] = overall;
  for (const auto& f : sweep.grid) {
    json jf;
    json labels = json::array();
    for (const auto& l : f.levels) labels.push_back(l.label);
    jf["levels"] = labels;
    json by = json::object();
    for (const auto& m : methods) {
      json per = json::object();
      for (const auto& l : f.levels) per[l.label] = ToJson(ComputeStats(SelectRuns(table, m, f.name, l.label)));
      by[m] = per;
    }
    jf["by_method"] = by;
    factors[f.name] = jf;
  }
  s["factors"] = factors;
  // The paper's Table I scene: the runs whose true box is paper_box's.
  json pb = json::object();
  for (const auto& m : methods) {
    std::vector<const RunRecord*> all, ref;
    for (const RunRecord* r : SelectRuns(table, m)) {
      if (std::abs(r->true_dim[0] - 0.0985) > 5e-4 || std::abs(r->true_dim[1] - 0.0475) > 5e-4 ||
          std::abs(r->true_dim[2] - 0.1198) > 5e-4)
        continue;
      all.push_back(r);
      bool reference = true;  // every other factor at its first (reference) level
      for (const auto& f : sweep.grid) {
        const std::string lab = LevelLabelOf(r->Lookup(f.name));
        bool box_factor = false;
        for (const auto& l : f.levels)
          for (const auto& kv : l.set)
            if (kv.first.rfind("boxes", 0) == 0) box_factor = true;
        if (!box_factor && lab != f.levels.front().label) reference = false;
      }
      if (reference) ref.push_back(r);
    }
    pb[m] = {{"all_conditions", ToJson(ComputeStats(all))}, {"reference_conditions", ToJson(ComputeStats(ref))}};
  }
  s["paper_box"] = pb;
  s["paper_table1"] = {{"real_cm", {9.85, 4.75, 11.98}},
                       {"measured_cm", {9.93, 4.93, 12.23}},
                       {"error_mm", {0.8, 1.8, 2.5}},
                       {"error_pct", {0.8, 3.8, 2.1}}};
  return s;
}

void WriteEvalOutputs(const Sweep& sweep, const EvalResult& result, const EvalOptions& options) {
  if (options.out_dir.empty()) return;
  MakeDirs(options.out_dir);
  const fs::path out(options.out_dir);
  WriteFileAtomic((out / "runs.csv").string(), RunsCsv(result.table));
  WriteFileAtomic((out / "runs.json").string(), RunsJson(result.table).dump(1) + "\n");
  WriteFileAtomic((out / "summary.json").string(), result.summary.dump(2) + "\n");
  std::vector<std::string> plots;
  if (options.plots) plots = WritePlots(sweep, result, options.out_dir);
  WriteFileAtomic((out / "report.md").string(), MakeReport(sweep, result, plots));
}

std::string DefaultSweepPath() {
  if (fs::exists("scenes/sweeps/default.json")) return "scenes/sweeps/default.json";
  return (fs::path(STEPOVER_SOURCE_ROOT) / "scenes/sweeps/default.json").string();
}

std::string DefaultResultsDir() {
  if (fs::exists("scenes/sweeps/default.json")) return "results";
  return (fs::path(STEPOVER_SOURCE_ROOT) / "results").string();
}

}  // namespace stepover::eval
