#pragma once
// `stepover bench-eval`: the evaluation benchmark (not a test). Evaluates evenly spaced
// pairs of a sweep at each thread count and reports, as Markdown, the wall time and
// pairs/s split into render and measure, the process CPU time (robust to a shared
// machine's load), and the machine with its load average before and after.
#include <string>
#include <vector>

#include "eval/evaluate.h"
#include "eval/sweep.h"

namespace stepover::eval {

struct EvalBenchmarkOptions {
  // Thread counts to run, in order (the first is the speed-up's reference).
  std::vector<int> threads = {1, 2};
  // Evaluate this many evenly spaced pairs of the sweep (0 = all of them).
  int pairs = 0;
  // The methods' names, as the report lists them ("paper,robust").
  std::string methods_label = "paper,robust";
  void Check() const;
};

// Runs the benchmark (one progress line per thread count on stderr) and returns its
// Markdown. `sweep_path` is the file as the user named it (quoted in the report).
std::string BenchmarkEvaluation(const Sweep& sweep, const std::string& sweep_path, const std::vector<Method>& methods,
                                const EvalBenchmarkOptions& options);

}  // namespace stepover::eval
