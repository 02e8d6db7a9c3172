#include "eval/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/environment.h"

namespace stepover::eval {
using json = nlohmann::json;

namespace {

std::string F(double v, int digits = 2) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

std::string Signed(double v, int digits = 1) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%+.*f", digits, v);
  return buf;
}

std::string Pct(double rate) { return std::isfinite(rate) ? F(100.0 * rate, 1) + " %" : "-"; }

std::string ErrorHeader(const std::string& first) {
  return "| " + first +
         " | n | detected | L mean mm (%) | L p95 | L max | W mean mm (%) | W p95 | W max | H mean mm (%) | H p95 | H max "
         "| decision acc. | unsafe |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
}

std::string ErrorRow(const std::string& first, const GroupStats& s) {
  std::ostringstream ss;
  ss << "| " << first << " | " << s.n << " | " << Pct(s.detection_rate);
  for (int a = 0; a < 3; ++a)
    ss << " | " << F(s.axis[a].abs_mean) << " (" << F(s.axis[a].rel_mean, 1) << ")"
       << " | " << F(s.axis[a].abs_p95) << " | " << F(s.axis[a].abs_max);
  ss << " | " << Pct(s.decision_accuracy) << " | " << Pct(s.unsafe_rate) << " |\n";
  return ss.str();
}

std::vector<std::string> Methods(const RunTable& t) {
  std::vector<std::string> m;
  for (const auto& r : t.runs)
    if (std::find(m.begin(), m.end(), r.method) == m.end()) m.push_back(r.method);
  return m;
}

bool IsSensorFactor(const GridFactor& f) {
  for (const auto& l : f.levels)
    for (const auto& kv : l.set)
      if (kv.first.rfind("sensor", 0) == 0) return true;
  return false;
}

}  // namespace

std::string MakeReport(const Sweep& sweep, const EvalResult& result, const std::vector<std::string>& plots) {
  const RunTable& t = result.table;
  const EvalTiming& tm = result.timing;
  const std::vector<std::string> methods = Methods(t);
  std::ostringstream md;
  md << "# stepover evaluation: `" << sweep.name << "`\n\n";
  const bool is_default = sweep.file.size() >= 26 && sweep.file.compare(sweep.file.size() - 26, 26, "scenes/sweeps/default.json") == 0;
  md << "Regenerate with `" << (is_default ? std::string("stepover eval` (the default sweep, `") + sweep.file + "`, into `results/`)"
                                            : "stepover eval " + sweep.file + "`")
     << ". " << tm.pairs << " stereo pairs x " << methods.size()
     << " methods = " << t.runs.size() << " runs. Base scene `" << sweep.base_file << "`; grid factors:";
  for (const auto& f : sweep.grid) md << " `" << f.name << "` (" << f.levels.size() << " levels)";
  if (sweep.random_count > 0) md << "; " << sweep.random_count << " random draws per cell";
  md << ".\n\n";
  md << ToMarkdown(CurrentEnvironment(tm.threads)) << "\n\n";
  md << "Timing: " << F(tm.wall_ms / 1000.0, 1) << " s wall on " << tm.threads << " threads (" << F(tm.pairs / std::max(1e-9, tm.wall_ms / 1000.0), 2)
     << " pairs/s): rendering " << F(tm.render_wall_ms / 1000.0, 1) << " s, measuring " << F(tm.measure_wall_ms / 1000.0, 1)
     << " s. CPU time " << F(tm.cpu_s, 1) << " s (render " << F(tm.render_cpu_s, 1) << " s, measure "
     << F(tm.measure_cpu_s, 1) << " s); the wall time depends on the machine's other load, the CPU time much less";
  if (tm.reused) md << " (" << tm.reused << " pairs read back from the dataset)";
  md << ".\n\n";
  md << "Errors are measured minus true, in mm (and % of the true dimension); mean, p95 and max of the absolute error "
        "over the detected runs. *Detected*: an obstacle was found. *Decision acc.*: the crossable verdict equals the "
        "ground truth's (a miss counts as wrong). *Unsafe*: crossable said where the truth is not, or a step height "
        "below the true height + clearance. L/W/H = length/width/height (length >= width).\n\n";

  md << "## All runs\n\n";
  md << "Covers " << t.runs.size() << " runs (" << tm.pairs << " pairs per method).\n\n" << ErrorHeader("method");
  for (const auto& m : methods) md << ErrorRow(m, ComputeStats(SelectRuns(t, m)));
  md << "\n";

  for (const GridFactor& f : sweep.grid) {
    md << "## By `" << f.name << "`\n\n";
    if (f.named_levels) {
      md << "Levels:";
      for (const auto& l : f.levels) {
        md << " **" << l.label << "** (";
        for (size_t i = 0; i < l.set.size(); ++i) md << (i ? ", " : "") << "`" << l.set[i].first << "` = " << l.set[i].second.dump();
        md << ");";
      }
      md << "\n\n";
    }
    for (const auto& m : methods) {
      const auto runs = SelectRuns(t, m);
      md << "### `" << f.name << "`, method `" << m << "` (" << runs.size() << " runs)\n\n" << ErrorHeader(f.name);
      for (const auto& l : f.levels) md << ErrorRow(l.label, ComputeStats(SelectRuns(t, m, f.name, l.label)));
      md << "\n";
    }
  }

  // The sweep's other factors (random choices, the tune/test split): their levels as the
  // runs carry them, in order of first appearance.
  // (Continuous random ranges have a value per run: their errors are in the plots.)
  // Every factor with its levels, grid and named, for the tables after these.
  std::vector<std::pair<std::string, std::vector<std::string>>> factors;
  for (const GridFactor& f : sweep.grid) {
    std::vector<std::string> labels;
    for (const auto& l : f.levels) labels.push_back(l.label);
    factors.emplace_back(f.name, labels);
  }
  std::vector<std::string> named;
  for (const ChoiceFactor& c : sweep.choices) named.push_back(c.name);
  if (sweep.tune_fraction >= 0) named.push_back("split");
  for (const std::string& name : named) {
    std::vector<std::string> labels;
    for (const auto& r : t.runs) {
      const nlohmann::json v = r.Lookup(name);
      if (v.is_null()) continue;
      const std::string l = LevelLabelOf(v);
      if (std::find(labels.begin(), labels.end(), l) == labels.end()) labels.push_back(l);
    }
    if (labels.empty()) continue;
    factors.emplace_back(name, labels);
    md << "## By `" << name << "`\n\n";
    for (const auto& m : methods) {
      const auto runs = SelectRuns(t, m);
      md << "### `" << name << "`, method `" << m << "` (" << runs.size() << " runs)\n\n" << ErrorHeader(name);
      for (const auto& l : labels) md << ErrorRow(l, ComputeStats(SelectRuns(t, m, name, l)));
      md << "\n";
    }
  }

  // How well each method's own 1-sigma covers its errors.
  md << "## Uncertainty: the reported 1-sigma against the errors\n\n"
        "Over the detected runs that report a finite sigma, the fraction whose |error| is within k sigma; a "
        "calibrated Gaussian sigma gives 68.3 / 95.4 / 99.7 %. n = runs with a sigma on that axis. In brackets, the "
        "95 % Wilson score interval: the true coverages that n runs cannot tell from the one seen (none for `all`, "
        "which counts three axes of the same runs).\n\n"
        "| method | axis | n | within 1 sigma | within 2 sigma | within 3 sigma |\n|---|---|---|---|---|---|\n";
  for (const auto& m : methods) {
    const GroupStats s = ComputeStats(SelectRuns(t, m));
    for (int a = 0; a < 4; ++a) {
      const SigmaCoverage& c = s.sigma_coverage[a];
      if (c.n == 0) continue;
      md << "| " << m << " | " << (a < 3 ? kAxes[a] : "all") << " | " << c.n;
      for (int k = 0; k < 3; ++k) {
        md << " | " << Pct(c.within[k]);
        if (std::isfinite(c.interval[k].lo))
          md << " (" << F(100.0 * c.interval[k].lo, 1) << "-" << F(100.0 * c.interval[k].hi, 1) << ")";
      }
      md << " |\n";
    }
  }
  md << "\n";

  // Where each method's floor plane came from (issue 12 item 3: the floor from the cloud,
  // the prior a prior): how often the fit was refused for calib.yml's, and what each costs.
  {
    bool any = false;
    for (const auto& r : t.runs) any = any || !r.floor_source.empty();
    if (any) {
      md << "## The floor plane: fitted to the cloud, or calib.yml's\n\n"
            "`fitted`: the plane the method fitted to its full-frame cloud; `calib_updated`: the fit was refused "
            "(too far from calib.yml's belief, too few floor points, nearly collinear ones) and calib.yml's floor, "
            "taken as a prior, was updated by the cloud's points near it; `calib`: calib.yml's floor as it stands "
            "(no update: too few points near it, points that make no plane or scatter like mismatches, or the "
            "update switched off). "
            "A method that stops "
            "before its floor stage has none. Errors as above; coverage: the fraction of the detected runs with "
            "|error| within 1 and 2 of its sigma, per axis.\n\n"
            "| method | floor | n | detected | L p95 mm | W p95 mm | H p95 mm | within 1 sigma L / W / H | "
            "within 2 sigma L / W / H | unsafe |\n|---|---|---|---|---|---|---|---|---|---|\n";
      for (const auto& m : methods)
        for (const char* source : {"fitted", "calib_updated", "calib"}) {
          std::vector<const RunRecord*> runs;
          for (const RunRecord* r : SelectRuns(t, m))
            if (r->floor_source == source) runs.push_back(r);
          if (runs.empty()) continue;
          const GroupStats g = ComputeStats(runs);
          md << "| " << m << " | " << source << " | " << g.n << " | " << Pct(g.detection_rate);
          for (int a = 0; a < 3; ++a) md << " | " << F(g.axis[a].abs_p95);
          for (int k = 0; k < 2; ++k) {
            md << " |";
            for (int a = 0; a < 3; ++a) md << (a ? " / " : " ") << Pct(g.sigma_coverage[a].within[k]);
          }
          md << " | " << Pct(g.unsafe_rate) << " |\n";
        }
      md << "\n";
    }
  }

  // Table I.
  const PaperTable1& t1 = kPaperTable1;
  md << "## The paper's Table I beside both methods on `paper_box`\n\n";
  md << "The paper's box (" << F(t1.real_cm[0]) << " x " << F(t1.real_cm[1]) << " x " << F(t1.real_cm[2])
     << " cm) in this sweep: the runs whose true box has paper_box's dimensions. "
        "*Reference conditions*: every non-box factor at its first level";
  std::vector<std::string> refs;
  for (const auto& f : sweep.grid)
    if (!IsBoxFactor(f)) refs.push_back("`" + f.name + "` = " + f.levels.front().label);
  for (size_t i = 0; i < refs.size(); ++i) md << (i ? ", " : " (") << refs[i] << (i + 1 == refs.size() ? ")" : "");
  md << ". Measured = mean measured dimension; error = mean signed error (mean |error| %).\n\n";
  md << "| | n | length cm | width cm | height cm | length error | width error | height error |\n|---|---|---|---|---|---|---|---|\n";
  md << "| paper: real box | 1";
  for (int a = 0; a < 3; ++a) md << " | " << F(t1.real_cm[a]);
  md << " | | | |\n| paper: measured | 1";
  for (int a = 0; a < 3; ++a) md << " | " << F(t1.measured_cm[a]);
  for (int a = 0; a < 3; ++a) md << " | " << Signed(t1.error_mm[a]) << " mm (" << F(t1.error_pct[a], 1) << " %)";
  md << " |\n";
  for (const auto& m : methods) {
    for (int pass = 0; pass < 2; ++pass) {
      const GroupStats s = ComputeStats(SelectPaperBoxRuns(t, sweep, m, pass == 0));
      md << "| " << m << ", " << (pass == 0 ? "reference conditions" : "all conditions") << " | " << s.n << " ("
         << s.detected << " detected)";
      for (int a = 0; a < 3; ++a) md << " | " << F(t1.real_cm[a] + s.axis[a].signed_mean / 10.0, 2);
      for (int a = 0; a < 3; ++a)
        md << " | " << Signed(s.axis[a].signed_mean) << " mm (" << F(s.axis[a].rel_mean, 1) << " %)";
      md << " |\n";
    }
  }
  md << "\n";

  // Budget.
  md << "## Measured error beside the analytic budget\n\n";
  md << "sigma_Z = Z^2 sigma_d / (f B) at the obstacle's median true depth Z: *budget* with the nominal sigma_d = "
        "0.1 px (good sub-pixel matching, method.md), *from EPE* with the method's measured mean disparity error in the "
        "true box region. Beside them the RMS error of each dimension (signed errors, detected runs).\n\n";
  for (const GridFactor& f : sweep.grid) {
    if (!IsSensorFactor(f) && &f != &sweep.grid.front()) continue;
    for (const auto& m : methods) {
      const auto runs = SelectRuns(t, m);
      md << "### `" << f.name << "`, method `" << m << "` (" << runs.size() << " runs)\n\n";
      md << "| " << f.name << " | n | Z m | sigma_Z budget mm | sigma_Z from EPE mm | disparity EPE px | L RMS mm | W RMS mm | H RMS mm |\n"
         << "|---|---|---|---|---|---|---|---|---|\n";
      for (const auto& l : f.levels) {
        const GroupStats s = ComputeStats(SelectRuns(t, m, f.name, l.label));
        md << "| " << l.label << " | " << s.n << " | " << F(s.obstacle_z, 3) << " | " << F(s.sigma_z_budget_mm) << " | "
           << F(s.sigma_z_epe_mm) << " | " << F(s.disp_epe, 3) << " | " << F(s.axis[0].rms) << " | " << F(s.axis[1].rms)
           << " | " << F(s.axis[2].rms) << " |\n";
      }
      md << "\n";
    }
  }

  // Dense disparity per condition (issue 12): where each method's disparity map covers
  // the true box and the visible floor, and how far off it is there.
  md << "## Dense disparity in the box and on the floor, per condition\n\n";
  md << "Means over every run (detected or not) whose method leaves a disparity map; *runs*: how many. *Box*: the true box's pixels in "
        "`mask_left`; *floor*: the floor's pixels the right camera sees too (`occlusion_left`). *Coverage*: the "
        "share of them with an estimate; *EPE*: mean |d - d_true| (px) over those, as the Middlebury SDK's avgerr.\n\n";
  for (const auto& [name, labels] : factors) {
    md << "### `" << name << "`\n\n| " << name
       << " | method | runs | box coverage | box EPE px | floor coverage | floor EPE px |\n|---|---|---|---|---|---|---|\n";
    for (const auto& l : labels)
      for (const auto& m : methods) {
        const GroupStats s = ComputeStats(SelectRuns(t, m, name, l));
        md << "| " << l << " | " << m << " | " << s.disp_runs << " | " << Pct(s.box_disp_coverage) << " | "
           << F(s.box_disp_epe, 3) << " | " << Pct(s.floor_disp_coverage) << " | " << F(s.floor_disp_epe, 3) << " |\n";
      }
    md << "\n";
  }

  // Per-stage figures.
  md << "## Per-stage figures (means over all runs of a method)\n\n";
  md << "| method | n | segmentation IoU | keypoints | matches | RANSAC inliers | disparity EPE px | bad-1 % | ms per pair |\n"
        "|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& m : methods) {
    const auto runs = SelectRuns(t, m);
    double sums[6] = {0, 0, 0, 0, 0, 0};
    int counts[6] = {0, 0, 0, 0, 0, 0};
    double ms = 0;
    for (const RunRecord* r : runs) {
      const double v[6] = {r->seg_iou, r->keypoints, r->matches, r->inliers, r->disp_epe, r->disp_bad1};
      for (int i = 0; i < 6; ++i)
        if (std::isfinite(v[i])) sums[i] += v[i], ++counts[i];
      ms += r->total_ms;
    }
    auto mean = [&](int i, int d) { return counts[i] ? F(sums[i] / counts[i], d) : std::string("-"); };
    md << "| " << m << " | " << runs.size() << " | " << mean(0, 3) << " | " << mean(1, 0) << " | " << mean(2, 0) << " | "
       << mean(3, 0) << " | " << mean(4, 3) << " | " << mean(5, 1) << " | " << F(runs.empty() ? NAN : ms / runs.size(), 0)
       << " |\n";
  }
  md << "\n";

  if (!plots.empty()) {
    md << "## Plots\n\n";
    for (const auto& p : plots) md << "![" << p << "](" << p << ")\n\n";
  }
  md << "Machine-readable: `summary.json` (these aggregates), `runs.csv` / `runs.json` (one row per pair and method).\n";
  return md.str();
}

}  // namespace stepover::eval
