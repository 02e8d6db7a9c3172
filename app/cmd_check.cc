// stepover check SUMMARY.json --bounds BOUNDS.json: the CI gate (eval/check.h). One
// line per bound on stdout (ok / BROKEN, measured value, limit); exit 1 if any bound
// is broken, 2 if the bounds file or the summary is malformed.
#include <cstdio>
#include <memory>
#include <string>

#include "app/command.h"
#include "eval/check.h"

namespace stepover::app {
namespace {

CommandRegistrar reg("check", "Check an evaluation's runs against error bounds (exit 1 naming each broken bound)",
                     [](CLI::App& sub) -> Runner {
  struct Args {
    std::string summary, bounds;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("SUMMARY", a->summary, "summary.json of stepover eval (runs.json is read from the same folder)")
      ->required();
  sub.add_option("--bounds", a->bounds, "Bounds file (contract 'Bounds file'), e.g. eval/bounds/ci.json")->required();
  return [a]() {
    const std::vector<eval::Bound> bounds = eval::LoadBounds(a->bounds);
    const eval::RunTable runs = eval::LoadRunsForSummary(a->summary);
    int broken = 0;
    for (const auto& r : eval::CheckBounds(runs, bounds)) {
      std::printf("%s\n", r.Line().c_str());
      broken += !r.ok;
    }
    std::printf("%d of %zu bounds broken\n", broken, bounds.size());
    return broken ? 1 : 0;
  };
});

}  // namespace
}  // namespace stepover::app
