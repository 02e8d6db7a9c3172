#pragma once
// `stepover eval`: renders (or reuses a dataset of) a sweep, measures every pair with
// each method, and writes runs.csv, runs.json, summary.json, report.md and plots.
//
// Work goes in batches: a batch of pairs is rendered in parallel (TBB, one pair per
// task), then every (pair, method) of the batch is measured in parallel, so memory
// stays bounded and the wall time splits cleanly into render and measure.
#include <array>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/decision.h"
#include "eval/metrics.h"
#include "eval/sweep.h"
#include "pipeline/measurement.h"
#include "pipeline/stereo_input.h"

namespace stepover::eval {

// A measuring method: the stereo input and the scene's robot -> measurement.
struct Method {
  std::string name;
  std::function<pipeline::Measurement(const pipeline::StereoInput&, const RobotSpec&)> run;
};
// "paper" (pipeline::MeasurePaper) and "robust" (pipeline::MeasureRobust) with their
// default options; InputError(--methods) on an unknown name.
std::vector<Method> MakeMethods(const std::vector<std::string>& names);

struct EvalOptions {
  std::string out_dir;      // results folder ("" = write nothing)
  std::string dataset_dir;  // reuse complete scenes of this dataset, render and add the others ("" = in memory)
  MetricsOptions metrics;
  int batch = 24;                 // pairs per render/measure batch (bounds memory)
  int contact_sheet_samples = 12; // pairs drawn in the contact sheet
  bool plots = true;              // gnuplot PNGs and the contact sheet
  bool progress = true;           // progress on stderr
  int threads = 0;                // recorded in the environment (the caller sets the ThreadLimit)
  std::vector<int> only;          // evaluate only these scene indices (benchmarks); empty = all
  void Check() const;
};

// A pair kept for the contact sheet.
struct ContactSample {
  std::string label;  // scene name and factor levels
  cv::Mat left;       // 8-bit BGR
  cv::Mat truth_mask; // CV_8U 255 = the true box
  std::vector<std::pair<std::string, cv::Mat>> method_masks;  // CV_8U 255 = segmented obstacle
};

struct EvalTiming {
  int pairs = 0, runs = 0, threads = 0;
  double wall_ms = 0;
  double render_wall_ms = 0, measure_wall_ms = 0;  // wall time of the render / measure phases
  double render_ms_sum = 0, measure_ms_sum = 0;    // summed per pair / per run
  int reused = 0;                                  // pairs read back from the dataset
  int resumed = 0;                                 // runs read back from an interrupted eval's journal
  // Process CPU time (all threads) of each phase: robust to a shared machine's load,
  // cpu / threads is the wall time an idle machine would need at perfect scaling.
  double cpu_s = 0, render_cpu_s = 0, measure_cpu_s = 0;
  nlohmann::json ToJson() const;
};

struct EvalResult {
  RunTable table;
  EvalTiming timing;
  std::vector<ContactSample> samples;
  nlohmann::json summary;
};

EvalResult Evaluate(const Sweep& sweep, const std::vector<Method>& methods, const EvalOptions& options);

// summary.json: per method, overall and per factor level, with the environment.
nlohmann::json Summarize(const Sweep& sweep, const RunTable& table, const EvalTiming& timing, int threads);

// Writes runs.csv, runs.json, summary.json, report.md and (options.plots) the plots,
// then removes the resume journal of options.out_dir (eval/eval_journal.h).
void WriteEvalOutputs(const Sweep& sweep, const EvalResult& result, const EvalOptions& options);

// The default sweep: scenes/sweeps/default.json of the data folder (core/environment.h
// DataDir: the installed share/stepover, or the source tree of the build tree the binary
// runs from), relative to the working folder when it lies inside it. The default results
// folder: results/ of the working folder.
std::string DefaultSweepPath();
std::string DefaultResultsDir();

// Runs of `method` whose factor `factor` has level `label` (label as GridLevel::label).
std::vector<const RunRecord*> SelectRuns(const RunTable& t, const std::string& method, const std::string& factor = "",
                                         const std::string& label = "");
std::string LevelLabelOf(const nlohmann::json& v);

// The paper's Table I (method.md), as it prints it: length, width, height.
struct PaperTable1 {
  std::array<double, 3> real_cm;
  std::array<double, 3> measured_cm;
  std::array<double, 3> error_mm;
  std::array<double, 3> error_pct;
};
inline constexpr PaperTable1 kPaperTable1 = {{9.85, 4.75, 11.98}, {9.93, 4.93, 12.23}, {0.8, 1.8, 2.5}, {0.8, 3.8, 2.1}};

// True for a grid factor that sets box keys (the box, not a condition).
bool IsBoxFactor(const GridFactor& f);
// Runs of `method` whose true box has the paper's dimensions (within 0.5 mm); with
// `reference_only`, only those at the reference conditions: every factor that is not a
// box factor at its first level.
std::vector<const RunRecord*> SelectPaperBoxRuns(const RunTable& t, const Sweep& sweep, const std::string& method,
                                                 bool reference_only);

}  // namespace stepover::eval
