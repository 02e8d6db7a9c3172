#pragma once
// report.md of an evaluation: per factor and method the error tables, the paper's
// Table I beside both methods on paper_box, the measured error beside the analytic
// budget, the plots. Every table states how many runs it covers.
#include <string>
#include <vector>

#include "eval/evaluate.h"
#include "eval/sweep.h"

namespace stepover::eval {

// `plots`: PNG paths relative to the report's folder.
std::string MakeReport(const Sweep& sweep, const EvalResult& result, const std::vector<std::string>& plots);

}  // namespace stepover::eval
