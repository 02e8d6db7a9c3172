#include "eval/evaluate.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>

#include <sys/resource.h>

#include <oneapi/tbb/parallel_for.h>
#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/error.h"
#include "core/json.h"
#include "core/progress.h"
#include "eval/dataset.h"
#include "eval/eval_journal.h"
#include "eval/plots.h"
#include "eval/report.h"
#include "pipeline/paper/paper_method.h"
#include "pipeline/robust/robust_method.h"
#include "pipeline/stereo_input.h"
#include "render/stereo_pair.h"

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
          {"measure_ms_per_run", runs > resumed ? measure_ms_sum / (runs - resumed) : 0.0},
          {"pairs_per_s", wall_ms > 0 ? pairs / (wall_ms / 1000.0) : 0.0},
          {"reused_from_dataset", reused},
          {"resumed_runs", resumed},
          {"cpu_s", cpu_s},
          {"render_cpu_s", render_cpu_s},
          {"measure_cpu_s", measure_cpu_s}};
}

std::string LevelLabelOf(const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

bool IsBoxFactor(const GridFactor& f) {
  for (const auto& l : f.levels)
    for (const auto& kv : l.set)
      if (kv.first.rfind("boxes", 0) == 0) return true;
  return false;
}

std::vector<const RunRecord*> SelectPaperBoxRuns(const RunTable& t, const Sweep& sweep, const std::string& method,
                                                 bool reference_only) {
  std::vector<const RunRecord*> out;
  for (const RunRecord* r : SelectRuns(t, method)) {
    bool paper_box = true;
    for (int a = 0; a < 3; ++a)
      if (std::abs(r->true_dim[a] - kPaperTable1.real_cm[a] / 100) > 5e-4) paper_box = false;
    if (!paper_box) continue;
    bool reference = true;
    if (reference_only)
      for (const auto& f : sweep.grid)
        if (!IsBoxFactor(f) && LevelLabelOf(r->Lookup(f.name)) != f.levels.front().label) reference = false;
    if (reference) out.push_back(r);
  }
  return out;
}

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
    // A batch expands its scenes again: the scene JSON of every pair of a long sweep
    // would be most of the memory that grows with its size.
    items.back().scene_json = json();
  }
  {
    std::vector<std::pair<std::string, json>> flat;
    json base = sweep.base;
    for (const auto& [k, v] : sweep.fixed) SetJsonPath(base, k, v, sweep.file);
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
  // The runs an interrupted eval into the same folder journaled (eval/eval_journal.h).
  std::unique_ptr<EvalJournal> journal;
  if (!options.out_dir.empty())
    journal = std::make_unique<EvalJournal>(options.out_dir,
                                            EvalJournalKey(items, result.table.base_keys, methods, options));
  std::vector<std::string> method_names;
  for (const Method& meth : methods) method_names.push_back(meth.name);
  // A pair is done when the journal holds every method's run and, for a contact-sheet
  // pair, its sample: it is neither rendered nor measured again.
  std::map<int, ContactSample> samples;  // by position in `items`
  std::vector<int> todo;                 // positions in `items` still to render and measure
  for (int i = 0; i < n; ++i) {
    bool done = journal != nullptr;
    for (int j = 0; j < m && done; ++j) done = journal->Find(items[i].index, methods[j].name) != nullptr;
    const bool sampled = std::find(sample_items.begin(), sample_items.end(), i) != sample_items.end();
    if (done && sampled) {
      std::optional<ContactSample> s = journal->LoadSample(items[i].index, method_names);
      if (s) samples[i] = std::move(*s);
      else done = false;
    }
    if (!done) todo.push_back(i);
  }
  const int resumed_pairs = n - static_cast<int>(todo.size());
  if (journal && resumed_pairs > 0 && options.progress)
    std::fprintf(stderr, "eval %s: resuming, %d of %d pairs measured by an interrupted eval (%s)\n", sweep.name.c_str(),
                 resumed_pairs, n, EvalJournal::JournalPath(options.out_dir).c_str());
  result.timing.resumed = resumed_pairs * m;
  Progress progress("eval " + sweep.name, static_cast<long>(todo.size()) * m, "runs");
  const int left = static_cast<int>(todo.size());
  // Results by position in `items`, then method: the order of an uninterrupted run.
  std::vector<std::vector<RunRecord>> by_item(n);
  for (int start = 0; start < left; start += options.batch) {
    const int count = std::min(options.batch, left - start);
    // Render (or read back) the batch.
    std::vector<Loaded> loaded(count);
    std::vector<SweepItem> batch_items(count);
    const auto tr = Clock::now();
    const double cr = ProcessCpuSeconds();
    tbb::parallel_for(0, count, 1, [&](int k) {
      batch_items[k] = ExpandItem(sweep, items[todo[start + k]].index);
      const SweepItem& item = batch_items[k];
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
      const SweepItem& item = batch_items[k];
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
    for (const auto& r : runs) result.timing.measure_ms_sum += r.total_ms;

    // Contact-sheet samples of this batch.
    for (int k = 0; k < count; ++k) {
      const int idx = todo[start + k];
      if (std::find(sample_items.begin(), sample_items.end(), idx) == sample_items.end()) continue;
      const SweepItem& item = batch_items[k];
      ContactSample s;
      s.label = item.name;
      for (const auto& [f, v] : item.factors) s.label += " " + LevelLabelOf(v);
      s.left = loaded[k].input.left.clone();
      s.truth_mask = loaded[k].pair.mask_left == (NearestTrueBox(loaded[k].pair.truth) + 1);
      for (int j = 0; j < m; ++j) s.method_masks.emplace_back(methods[j].name, masks[static_cast<size_t>(k) * m + j]);
      if (journal) journal->SaveSample(item.index, s);
      samples[idx] = std::move(s);
    }
    // The batch's runs are journaled (after its samples): a kill from here on loses none.
    if (journal) journal->Append(runs);
    for (int k = 0; k < count; ++k)
      for (int j = 0; j < m; ++j) by_item[todo[start + k]].push_back(std::move(runs[static_cast<size_t>(k) * m + j]));
  }
  progress.Finish();
  for (int i = 0; i < n; ++i) {
    if (by_item[i].empty()) {
      for (int j = 0; j < m; ++j) {
        RunRecord r = *journal->Find(items[i].index, methods[j].name);
        r.factors = items[i].factors;  // in the sweep's order (runs.json's objects sort keys)
        r.keys = items[i].keys;
        by_item[i].push_back(std::move(r));
      }
    }
    for (RunRecord& r : by_item[i]) result.table.AddRun(std::move(r));
    std::vector<RunRecord>().swap(by_item[i]);
  }
  for (auto& [idx, s] : samples) result.samples.push_back(std::move(s));
  result.timing.pairs = n;
  result.timing.runs = n * m;
  result.timing.threads = options.threads;
  result.timing.wall_ms = MsSince(t0);
  result.timing.cpu_s = ProcessCpuSeconds() - cpu0;
  // The manifest changes only when scenes were added (a complete dataset may be read-only).
  if (!options.dataset_dir.empty() && result.timing.reused < left) WriteManifest(options.dataset_dir, sweep, kitti_dataset);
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
      {"disparity_epe_px", "mean |d - d_true| (px) in the true box's pixels, over detected runs"},
      {"dense_disparity", "over every run with a disparity map (runs): coverage (share of pixels with an estimate) "
                          "and EPE (mean |d - d_true| px over them) in the true box's pixels and on the floor the "
                          "right camera sees too"},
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
  for (const auto& m : methods)
    pb[m] = {{"all_conditions", ToJson(ComputeStats(SelectPaperBoxRuns(table, sweep, m, false)))},
             {"reference_conditions", ToJson(ComputeStats(SelectPaperBoxRuns(table, sweep, m, true)))}};
  s["paper_box"] = pb;
  const PaperTable1& t1 = kPaperTable1;
  s["paper_table1"] = {{"real_cm", t1.real_cm},
                       {"measured_cm", t1.measured_cm},
                       {"error_mm", t1.error_mm},
                       {"error_pct", t1.error_pct}};
  return s;
}

void WriteEvalOutputs(const Sweep& sweep, const EvalResult& result, const EvalOptions& options) {
  if (options.out_dir.empty()) return;
  MakeDirs(options.out_dir);
  const fs::path out(options.out_dir);
  WriteFileAtomic((out / "runs.csv").string(), RunsCsv(result.table));
  WriteFileAtomic((out / "runs.json").string(), RunsJsonText(result.table));
  WriteFileAtomic((out / "summary.json").string(), result.summary.dump(2) + "\n");
  std::vector<std::string> plots;
  if (options.plots) plots = WritePlots(sweep, result, options.out_dir);
  WriteFileAtomic((out / "report.md").string(), MakeReport(sweep, result, plots));
  EvalJournal::Remove(options.out_dir);  // every output is written: nothing to resume
}

std::string DefaultSweepPath() {
  const fs::path sweep = fs::path(DataDir()) / "scenes/sweeps/default.json";
  // Within the working folder (a source checkout run from its root): relative, so that
  // the reports name `scenes/sweeps/default.json` whatever folder the checkout is in.
  std::error_code ec;
  const fs::path rel = fs::relative(sweep, fs::current_path(ec), ec);
  if (!ec && !rel.empty() && *rel.begin() != "..") return rel.string();
  return sweep.string();
}

std::string DefaultResultsDir() { return "results"; }

}  // namespace stepover::eval
