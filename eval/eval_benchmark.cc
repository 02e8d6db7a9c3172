#include "eval/eval_benchmark.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/environment.h"
#include "core/error.h"
#include "core/threads.h"

namespace stepover::eval {
namespace {

std::string LoadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a.empty() ? "unknown" : a + " " + b + " " + c;
}

std::string Join(const std::vector<int>& v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + std::to_string(v[i]);
  return s;
}

}  // namespace

void EvalBenchmarkOptions::Check() const {
  STEPOVER_CHECK_GE(threads.size(), size_t{1});
  for (int t : threads) STEPOVER_CHECK_GE(t, 1);
  STEPOVER_CHECK_GE(pairs, 0);
}

std::string BenchmarkEvaluation(const Sweep& sweep, const std::string& sweep_path, const std::vector<Method>& methods,
                                const EvalBenchmarkOptions& options) {
  options.Check();
  EvalOptions o;
  o.plots = false;
  o.contact_sheet_samples = 0;
  o.progress = false;
  const int total = sweep.NumScenes();
  const int k = options.pairs > 0 ? std::min(options.pairs, total) : total;
  for (int i = 0; i < k; ++i) o.only.push_back(static_cast<int>(static_cast<long>(i) * total / k));

  std::ostringstream md;
  md << "# Evaluation benchmark: `" << sweep.name << "`\n\n"
     << "`stepover bench-eval " << sweep_path << " --threads-list " << Join(options.threads) << " --pairs " << k
     << "`: " << k << " of the sweep's " << total << " pairs (evenly spaced), methods " << options.methods_label
     << ". Render = wall time of the render phases, measure = of the measuring phases (both methods).\n\n"
     << ToMarkdown(CurrentEnvironment(options.threads.back())) << "\n\n"
     << "Load average at start (the machine is shared): " << LoadAverage() << ".\n\n"
     << "Wall times are contaminated by the other users' load; the CPU seconds (all threads of this process) "
        "are not, and CPU / threads is what an idle machine would take at perfect scaling.\n\n"
     << "| threads | pairs | wall s | pairs/s | render wall s | measure wall s | CPU s | render CPU s | measure CPU s "
        "| render ms/pair | measure ms/run | wall speed-up |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  double base_wall = 0;
  for (int t : options.threads) {
    ThreadLimit limit(t);
    o.threads = t;
    const EvalResult r = Evaluate(sweep, methods, o);
    const EvalTiming& tm = r.timing;
    if (base_wall == 0) base_wall = tm.wall_ms;
    char row[512];
    std::snprintf(row, sizeof(row), "| %d | %d | %.1f | %.2f | %.1f | %.1f | %.1f | %.1f | %.1f | %.0f | %.0f | %.2fx |\n",
                  t, tm.pairs, tm.wall_ms / 1000, tm.pairs / (tm.wall_ms / 1000), tm.render_wall_ms / 1000,
                  tm.measure_wall_ms / 1000, tm.cpu_s, tm.render_cpu_s, tm.measure_cpu_s,
                  tm.render_ms_sum / std::max(1, tm.pairs), tm.measure_ms_sum / std::max(1, tm.runs),
                  base_wall / tm.wall_ms);
    md << row;
    std::fprintf(stderr, "bench-eval: %d threads done: %s", t, row);
  }
  md << "\nLoad average at the end: " << LoadAverage() << ".\n";
  return md.str();
}

}  // namespace stepover::eval
