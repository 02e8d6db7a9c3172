// libFuzzer target: a sweep file (eval/sweep.h LoadSweep) and its expansion (ExpandItem
// with random.choices/require and split, BuildScene) must give scenes or an InputError,
// never a crash, a hang or undefined behaviour.
//
// Input: the sweep file, optionally followed by a line "----" and the base scene file
// (else a small fixed one); written as sweep.json and base.json side by side.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.h"
#include "eval/sweep.h"
#include "fuzz/fuzz_util.h"

namespace {
const char* const kBase = R"({"name": "b", "camera": {"width": 64, "height": 48, "fx": 60, "fy": 60},
  "boxes": [{"size": [0.1, 0.05, 0.12], "position": [0.45, 0.0], "yaw": 15}], "render": {"spp": 1}})";
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace stepover;
  std::string sweep_text = fuzz::AsString(data, size), base_text = kBase;
  const size_t sep = sweep_text.find("\n----\n");
  if (sep != std::string::npos) {
    base_text = sweep_text.substr(sep + 6);
    sweep_text.resize(sep);
  }
  fuzz::WriteInput(base_text, "base.json");
  const std::string path = fuzz::WriteInput(sweep_text, "sweep.json");
  try {
    eval::Sweep sweep = eval::LoadSweep(path);
    // Bounded work per input: a few attempts of random.require, three scenes.
    sweep.require.max_attempts = std::min(sweep.require.max_attempts, 4);
    const int n = sweep.NumScenes();
    STEPOVER_FUZZ_EXPECT(n >= 1);
    sweep.FactorNames();
    for (int i : {0, n / 2, n - 1}) {
      const eval::SweepItem item = eval::ExpandItem(sweep, i);
      STEPOVER_FUZZ_EXPECT(item.index == i);
      eval::BuildScene(sweep, item);
    }
  } catch (const InputError&) {
  }
  return 0;
}
