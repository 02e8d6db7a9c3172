// stepover eval [SWEEP.json] [--out DIR] [--dataset DIR] [--methods paper,robust]:
// renders (or reuses a dataset of) a sweep, measures each pair with each method and
// writes runs.csv, runs.json, summary.json, report.md and plots (eval/evaluate.h).
// With no SWEEP: the data folder's scenes/sweeps/default.json into ./results.
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>

#include "app/command.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/threads.h"
#include "eval/evaluate.h"
#include "eval/sweep.h"

namespace stepover::app {
namespace {

std::vector<std::string> SplitComma(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

CommandRegistrar reg("eval", "Render and measure a sweep with both methods; write the metrics tables, report and plots",
                     [](CLI::App& sub) -> Runner {
  struct Args {
    std::string sweep, out, dataset, methods = "paper,robust", split;
    int threads = 0, samples = 12, batch = 24, first = 0;
    double sigma_d = 0.1;
    bool no_plots = false, quiet = false;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("SWEEP", a->sweep, "Sweep file (default: scenes/sweeps/default.json of the installed data, <prefix>/share/stepover)");
  sub.add_option("--out", a->out, "Results folder (default: ./results with the default sweep, else ./eval_<sweep name>)");
  sub.add_option("--dataset", a->dataset,
                 "Reuse the complete scenes of this dataset folder (stepover dataset); missing ones are rendered and added");
  sub.add_option("--methods", a->methods, "Comma-separated methods: paper, robust")->capture_default_str();
  sub.add_option("--sigma-d", a->sigma_d, "Nominal disparity precision (px) of the analytic budget Z^2 sigma_d / (f B)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  sub.add_option("--samples", a->samples, "Pairs in the contact sheet")->capture_default_str()->check(CLI::NonNegativeNumber);
  sub.add_option("--batch", a->batch, "Pairs rendered then measured per batch (bounds memory)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  sub.add_option("--split", a->split,
                 "Only the scenes of this half of a sweep with a `split` (tune: choose parameters on it; test: report "
                 "on it)")
      ->check(CLI::IsMember({"tune", "test"}));
  sub.add_option("--first", a->first, "Only the first N scenes (of the split, when given); 0 = all")
      ->check(CLI::NonNegativeNumber);
  sub.add_flag("--no-plots", a->no_plots, "Skip the gnuplot plots and the contact sheet");
  sub.add_flag("--quiet", a->quiet, "No progress on stderr");
  AddThreadsOption(sub, a->threads);
  return [a]() {
    ThreadLimit limit(a->threads);
    if (a->quiet) Progress::SetGloballyEnabled(false);
    const bool default_sweep = a->sweep.empty();
    const std::string path = default_sweep ? eval::DefaultSweepPath() : a->sweep;
    const eval::Sweep sweep = eval::LoadSweep(path);
    eval::EvalOptions o;
    o.out_dir = !a->out.empty() ? a->out : default_sweep ? eval::DefaultResultsDir() : "eval_" + sweep.name;
    o.dataset_dir = a->dataset;
    o.metrics.sigma_d_px = a->sigma_d;
    o.contact_sheet_samples = a->samples;
    o.batch = a->batch;
    o.plots = !a->no_plots;
    o.progress = !a->quiet;
    o.threads = limit.threads();
    if (!a->split.empty() && sweep.tune_fraction < 0)
      throw InputError(path, "split", "a split ({\"tune\": F}) for --split " + a->split);
    if (!a->split.empty() || a->first > 0) {
      for (int i = 0; i < sweep.NumScenes(); ++i) {
        if (!a->split.empty() && eval::SplitOf(eval::ExpandItem(sweep, i).seed, sweep.tune_fraction) != a->split)
          continue;
        o.only.push_back(i);
        if (a->first > 0 && static_cast<int>(o.only.size()) >= a->first) break;
      }
      if (o.only.empty()) throw InputError(path, "split", "at least one scene in the " + a->split + " half");
    }
    const std::vector<eval::Method> methods = eval::MakeMethods(SplitComma(a->methods));
    CheckWritableDir(o.out_dir);  // a read-only --out fails now, not after the sweep
    const eval::EvalResult r = eval::Evaluate(sweep, methods, o);
    eval::WriteEvalOutputs(sweep, r, o);
    std::fprintf(stderr, "eval %s: %d pairs, %d runs in %.1f s (render %.1f s, measure %.1f s) -> %s\n",
                 sweep.name.c_str(), r.timing.pairs, r.timing.runs, r.timing.wall_ms / 1000.0,
                 r.timing.render_wall_ms / 1000.0, r.timing.measure_wall_ms / 1000.0, o.out_dir.c_str());
    return 0;
  };
});

}  // namespace
}  // namespace stepover::app
