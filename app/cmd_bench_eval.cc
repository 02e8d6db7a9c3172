// stepover bench-eval [SWEEP] [--threads-list 1,2] [--pairs N] [--out FILE]: the
// evaluation benchmark (not a test): wall time and pairs/s of a sweep split into
// render and measure, at each thread count, with the machine (eval/eval_benchmark.h).
// Writes Markdown.
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "app/command.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/progress.h"
#include "eval/eval_benchmark.h"
#include "eval/evaluate.h"
#include "eval/sweep.h"

namespace stepover::app {
namespace {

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
    eval::EvalBenchmarkOptions options;
    options.threads.clear();
    {
      std::stringstream ss(a->threads_list);
      std::string t;
      while (std::getline(ss, t, ',')) {
        char* end = nullptr;
        const long v = std::strtol(t.c_str(), &end, 10);
        if (t.empty() || *end || v < 1 || v > 1024) throw InputError("--threads-list", t, "positive thread counts");
        options.threads.push_back(static_cast<int>(v));
      }
    }
    if (options.threads.empty()) throw InputError("--threads-list", a->threads_list, "at least one thread count");
    std::vector<std::string> mnames;
    {
      std::stringstream ss(a->methods);
      std::string m;
      while (std::getline(ss, m, ',')) mnames.push_back(m);
    }
    const std::vector<eval::Method> methods = eval::MakeMethods(mnames);
    options.pairs = a->pairs;
    options.methods_label = a->methods;
    const std::string md = eval::BenchmarkEvaluation(sweep, path, methods, options);
    std::printf("%s", md.c_str());
    if (!a->out.empty()) WriteFileAtomic(a->out, md);
    return 0;
  };
});

}  // namespace
}  // namespace stepover::app
