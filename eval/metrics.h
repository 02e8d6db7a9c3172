#pragma once
// Per-run figures (runs.csv / runs.json) and their aggregates (summary.json).
//
// A run is one stereo pair measured by one method. Errors are signed, measured minus
// true. Aggregates over a group of runs:
//   detection_rate    = detected / n
//   abs_error_mm/rel_error_pct mean, p95, max per axis, over the detected runs
//                       (p95: linear interpolation between order statistics, as numpy);
//                       axis "all" pools the three axes of every detected run
//   decision_accuracy = runs whose crossable verdict equals the truth's / n (a missed
//                       obstacle counts as a wrong verdict)
//   unsafe_rate       = runs that say crossable where the truth is not, or whose step
//                       height is below the true height + clearance / n
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "pipeline/measurement.h"
#include "render/stereo_pair.h"

namespace stepover::eval {

inline const char* const kAxes[3] = {"length", "width", "height"};

struct RunRecord {
  std::string scene;
  int index = 0;
  std::string method;
  std::vector<std::pair<std::string, nlohmann::json>> factors;  // sweep factor -> value
  std::vector<std::pair<std::string, nlohmann::json>> keys;     // scene paths the sweep set -> value

  double true_dim[3] = {0, 0, 0};  // length, width, height (m)
  bool gt_crossable = false;
  double gt_step_height = 0, gt_step_length = 0;
  double clearance = 0;

  bool detected = false;
  std::string reason;
  double meas_dim[3] = {NAN, NAN, NAN};
  double sigma_dim[3] = {NAN, NAN, NAN};  // 1-sigma where the method gives one
  bool crossable = false;
  double step_height = NAN, step_length = NAN;

  // Per-stage figures (NaN where the method has no such stage).
  double seg_iou = NAN;
  double keypoints = NAN, matches = NAN, inliers = NAN;
  double disp_epe = NAN, disp_bad05 = NAN, disp_bad1 = NAN, disp_bad2 = NAN, disp_coverage = NAN;
  // The same on the visible floor (mask_left 0, not hidden from the right camera): mean
  // |d - gt| and bad-1 % over the covered pixels, the covered fraction (issue 12).
  double floor_disp_epe = NAN, floor_disp_bad1 = NAN, floor_disp_coverage = NAN;
  // Where the method's floor plane came from, as its floor_fit stage says: "fitted" (from
  // the cloud), "calib_updated" (the fit refused, calib.yml's prior updated by the cloud)
  // or "calib" (the fit refused, calib.yml's prior as it stands); empty for a method with
  // no such stage, or a run that stopped before it.
  std::string floor_source;
  double obstacle_z = NAN;       // median true depth over the obstacle (m)
  double sigma_z_budget = NAN;   // Z^2 sigma_d / (f B) with the nominal sigma_d (m)
  double sigma_z_epe = NAN;      // the same with the measured EPE as sigma_d (m)
  std::vector<std::pair<std::string, double>> stage_ms;
  double total_ms = 0, render_ms = 0;

  double ErrorMm(int axis) const { return (meas_dim[axis] - true_dim[axis]) * 1000.0; }
  double ErrorPct(int axis) const { return (meas_dim[axis] - true_dim[axis]) / true_dim[axis] * 100.0; }
  bool DecisionCorrect() const { return detected && crossable == gt_crossable; }
  bool Unsafe() const;
  // The value of a sweep factor or scene key of this run (null when absent).
  nlohmann::json Lookup(const std::string& key) const;
};

struct MetricsOptions {
  double sigma_d_px = 0.1;  // nominal disparity precision of the analytic budget (method.md)
  void Check() const;
};

// Fills a run from the ground truth of `pair`, the measurement and the sweep item's
// factors (true box: the one nearest the camera, whose id the left mask carries).
RunRecord MakeRun(const render::StereoPair& pair, const pipeline::Measurement& m,
                  const MetricsOptions& options);

// Index in truth.json's boxes of the box nearest the left camera (smallest corner
// depth), whose mask id is index + 1; -1 when there is none.
int NearestTrueBox(const nlohmann::json& truth);

struct AxisStats {
  int n = 0;
  double abs_mean = NAN, abs_p95 = NAN, abs_max = NAN;  // mm
  double rel_mean = NAN, rel_p95 = NAN, rel_max = NAN;  // percent
  double signed_mean = NAN;                              // mm
  double rms = NAN;                                      // mm
};

// The 95 % Wilson score interval of a proportion seen in n trials: the range of true
// rates that n runs cannot tell from the one seen (19 of 24: 0.60-0.91; 205 of 243:
// 0.79-0.88). NaN for n = 0.
struct Interval {
  double lo = NAN, hi = NAN;
};
Interval WilsonInterval(double proportion, int n, double z = 1.959964);

// How often the method's own 1-sigma covers its error, per axis: over the detected runs
// that report a finite sigma, the fraction with |error| <= k sigma (k = 1, 2, 3; a
// calibrated Gaussian sigma gives 0.683, 0.954, 0.997).
struct SigmaCoverage {
  int n = 0;
  double within[3] = {NAN, NAN, NAN};
  // Each within[k]'s Wilson interval; none for "all", whose n counts three axes of the
  // same runs, which are not independent trials.
  Interval interval[3];
};

struct GroupStats {
  int n = 0, detected = 0;
  SigmaCoverage sigma_coverage[4];  // length, width, height, all
  double detection_rate = NAN, decision_accuracy = NAN, unsafe_rate = NAN;
  AxisStats axis[4];  // length, width, height, all
  double sigma_z_budget_mm = NAN, sigma_z_epe_mm = NAN, obstacle_z = NAN;  // means
  double disp_epe = NAN, seg_iou = NAN;                                    // means
  // Dense disparity over every run that has it, detected or not (means): in the true
  // box (coverage, EPE px) and on the visible floor.
  double box_disp_coverage = NAN, box_disp_epe = NAN, floor_disp_coverage = NAN, floor_disp_epe = NAN;
  int disp_runs = 0;  // runs with a coverage figure (box or floor): the means' n
  double ms_mean = NAN;
};

GroupStats ComputeStats(const std::vector<const RunRecord*>& runs);
nlohmann::json ToJson(const GroupStats& s);
// A named metric of the bounds file: "abs_error_mm.p95" with axis, "detection_rate",
// "sigma_coverage.1" / ".2" / ".3" with axis (NaN when no run reports a sigma), ...
// Returns false when the metric or axis is unknown. `interval`, when given, gets the
// metric's Wilson interval where it is a proportion of independent runs (the rates, over
// every run; sigma_coverage per axis, over the runs with a sigma); else it is left as is.
bool MetricValue(const GroupStats& s, const std::string& metric, const std::string& axis, double& value,
                 Interval* interval = nullptr);

// Column order: the factor names in sweep order, then the stage names in order of
// first appearance.
struct RunTable {
  std::vector<RunRecord> runs;
  std::vector<std::string> factor_names;
  nlohmann::json base_keys;  // flattened base scene: key -> value (for `where` on constant keys)
  void AddRun(RunRecord run);  // keeps factor/stage columns
  std::vector<std::string> StageNames() const;
};

std::string RunsCsv(const RunTable& table);
nlohmann::json RunsJson(const RunTable& table);
// RunsJson(table).dump(1) + "\n", byte for byte, built one run at a time (what
// runs.json holds: a long sweep's document is never in memory whole).
std::string RunsJsonText(const RunTable& table);
// Reads runs.json back (InputError naming `file` when malformed).
RunTable RunsFromJson(const nlohmann::json& j, const std::string& file);

}  // namespace stepover::eval
