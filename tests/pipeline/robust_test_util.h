#pragma once
// Shared by the robust method's tests: scenes from scenes/*.json (or built in code),
// rendered in the test, turned into the pipeline's input.
#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

#include "pipeline/robust/robust_method.h"
#include "pipeline/stereo_input.h"
#include "render/scene.h"
#include "render/stereo_pair.h"
#include "tests/render_cache.h"

namespace stepover::pipeline::testing {

inline render::Scene LoadRepoScene(const std::string& name, int spp = 2) {
  render::Scene s = render::LoadScene(std::string(STEPOVER_SOURCE_DIR) + "/scenes/" + name + ".json");
  s.render.spp = spp;
  return s;
}

inline StereoInput InputFromPair(const render::StereoPair& pair) {
  return MakeStereoInput(pair.left, pair.right, pair.calib, "(rendered in the test)");
}

struct TruthBox {
  double length = 0, width = 0, height = 0;
};

inline TruthBox TruthOf(const render::StereoPair& pair, int k = 0) {
  const auto& b = pair.truth.at("boxes").at(k);
  return {b.at("length").get<double>(), b.at("width").get<double>(), b.at("height").get<double>()};
}

// Rendered in the test, or read from the shared render cache (tests/render_cache.h).
inline render::StereoPair Render(const render::Scene& scene) { return stepover::testing::RenderForTest(scene); }

}  // namespace stepover::pipeline::testing
