// stepover check SUMMARY.json --bounds BOUNDS.json: the CI gate (eval/check.h). One
// line per bound on stdout (ok / BROKEN / GAP, measured value, limit); exit 1 if any
// bound is broken (a known gap, a bound with "gap", only with --strict), 2 if the bounds
// file or the summary is malformed.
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
    bool strict = false;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("SUMMARY", a->summary, "summary.json of stepover eval (runs.json is read from the same folder)")
      ->required();
  sub.add_option("--bounds", a->bounds, "Bounds file (contract 'Bounds file'), e.g. eval/bounds/ci.json")->required();
  sub.add_flag("--strict", a->strict, "A known gap (a bound with \"gap\": a goal not met yet) fails too");
  return [a]() {
    const std::vector<eval::Bound> bounds = eval::LoadBounds(a->bounds);
    const eval::RunTable runs = eval::LoadRunsForSummary(a->summary);
    int broken = 0, gaps = 0, closed = 0;
    for (const auto& r : eval::CheckBounds(runs, bounds)) {
      std::printf("%s\n", r.Line().c_str());
      broken += r.Fails(a->strict);
      gaps += !r.ok && !r.bound.gap.empty();
      closed += r.ok && !r.bound.gap.empty();
    }
    std::printf("%d of %zu bounds broken", broken, bounds.size());
    if (gaps || closed)
      std::printf("; %d known gap%s (goals not met yet%s)%s", gaps, gaps == 1 ? "" : "s",
                  a->strict ? ", counted as broken: --strict" : ", not failing",
                  closed ? (", " + std::to_string(closed) + " gap(s) closed: remove their gap notes").c_str() : "");
    std::printf("\n");
    return broken ? 1 : 0;
  };
});

}  // namespace
}  // namespace stepover::app
