// stepover bench-eval [SWEEP] [--threads-list 1,2] [--pairs N] [--out FILE]: the
// evaluation benchmark (not a test): wall time and pairs/s of a sweep split into
// render and measure, at each thread count, with the machine. Writes Markdown.
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include "app/command.h"
#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/threads.h"
#include "eval/evaluate.h"
#include "eval/sweep.h"

namespace stepover::app {
namespace {

std::string LoadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a.empty() ? "unknown" : a + " " + b + " " + c;
}

CommandRegistrar reg("bench-eval", "Benchmark the evaluation: wall time, pairs/s, render vs measure, thread scaling",
                     [](CLI::App& sub) -> Runner {
  struct Args {
    std::string sweep, out, threads_list = "1,2", methods = "paper,robust";
    int pairs = 0;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("SWEEP", a->sweep, "Sweep file (default: scenes/sweeps/default.json)");
  sub.add_option("--threads-list", a->threads_list, "Comma-separated thread counts to run")->capture_default_str();
  sub.add_option("--pairs", a->pairs, "Evaluate this many evenly spaced pairs of the sweep (0 = all)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  sub.add_option("--methods", a->methods, "Comma-separated methods")->capture_default_str();
  sub.add_option("--out", a->out, "Write the Markdown table here (also printed on stdout)");
  return [a]() {
    Progress::SetGloballyEnabled(false);
    const std::string path = a->sweep.empty() ? eval::DefaultSweepPath() : a->sweep;
    const eval::Sweep sweep = eval::LoadSweep(path);
    std::vector<int> threads;
    {
      std::stringstream ss(a->threads_list);
      std::string t;
      while (std::getline(ss, t, ',')) {
        char* end = nullptr;
        const long v = std::strtol(t.c_str(), &end, 10);
        if (t.empty() || *end || v < 1 || v > 1024) throw InputError("--threads-list", t, "positive thread counts");
        threads.push_back(static_cast<int>(v));
      }
    }
    std::vector<std::string> mnames;
    {
      std::stringstream ss(a->methods);
      std::string m;
      while (std::getline(ss, m, ',')) mnames.push_back(m);
    }
    const std::vector<eval::Method> methods = eval::MakeMethods(mnames);
    eval::EvalOptions o;
    o.plots = false;
    o.contact_sheet_samples = 0;
    o.progress = false;
    const int total = sweep.NumScenes();
    const int k = a->pairs > 0 ? std::min(a->pairs, total) : total;
    for (int i = 0; i < k; ++i) o.only.push_back(static_cast<int>(static_cast<long>(i) * total / k));

    std::ostringstream md;
    md << "# Evaluation benchmark: `" << sweep.name << "`\n\n"
       << "`stepover bench-eval " << path << " --threads-list " << a->threads_list << " --pairs " << k << "`: "
       << k << " of the sweep's " << total << " pairs (evenly spaced), methods " << a->methods
       << ". Render = wall time of the render phases, measure = of the measuring phases (both methods).\n\n"
       << ToMarkdown(CurrentEnvironment(threads.empty() ? 0 : threads.back())) << "\n\n"
       << "Load average at start (the machine is shared): " << LoadAverage() << ".\n\n"
       << "Wall times are contaminated by the other users' load; the CPU seconds (all threads of this process) "
          "are not, and CPU / threads is what an idle machine would take at perfect scaling.\n\n"
       << "| threads | pairs | wall s | pairs/s | render wall s | measure wall s | CPU s | render CPU s | measure CPU s "
          "| render ms/pair | measure ms/run | wall speed-up |\n"
       << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    double base_wall = 0;
    for (int t : threads) {
      ThreadLimit limit(t);
      o.threads = t;
      const eval::EvalResult r = eval::Evaluate(sweep, methods, o);
      const eval::EvalTiming& tm = r.timing;
      if (base_wall == 0) base_wall = tm.wall_ms;
      char row[512];
      std::snprintf(row, sizeof(row), "| %d | %d | %.1f | %.2f | %.1f | %.1f | %.1f | %.1f | %.1f | %.0f | %.0f | %.2fx |\n",
                    t, tm.pairs, tm.wall_ms / 1000, tm.pairs / (tm.wall_ms / 1000), tm.render_wall_ms / 1000,
                    tm.measure_wall_ms / 1000, tm.cpu_s, tm.render_cpu_s, tm.measure_cpu_s,
                    tm.render_ms_sum / std::max(1, tm.pairs),
                    tm.measure_ms_sum / std::max(1, tm.runs), base_wall / tm.wall_ms);
      md << row;
      std::fprintf(stderr, "bench-eval: %d threads done: %s", t, row);
    }
    md << "\nLoad average at the end: " << LoadAverage() << ".\n";
    std::printf("%s", md.str().c_str());
    if (!a->out.empty()) WriteFileAtomic(a->out, md.str());
    return 0;
  };
});

}  // namespace
}  // namespace stepover::app
