#pragma once
// Small scenes for the render tests: the repository's scene files, shrunk to a
// lower resolution with the same field of view so that a test renders in well
// under a second.
#include <cstdlib>
#include <string>

#include "render/scene.h"

namespace stepover::render::testing {

inline std::string SceneFile(const std::string& name) {
  return std::string(STEPOVER_SOURCE_DIR) + "/scenes/" + name + ".json";
}

// Scratch folder for a test's outputs.
inline std::string TestDir(const std::string& name) {
  const char* tmp = std::getenv("STEPOVER_TEST_TMP");
  return std::string(tmp ? tmp : "/tmp") + "/render_tests/" + name;
}

// Loads scenes/NAME.json and scales the image by `factor` (0.5: 640x480 -> 320x240),
// keeping the field of view; `spp` samples per pixel.
inline Scene SmallScene(const std::string& name, double factor = 0.5, int spp = 1) {
  Scene s = LoadScene(SceneFile(name));
  CameraSpec& c = s.camera;
  c.width = static_cast<int>(c.width * factor);
  c.height = static_cast<int>(c.height * factor);
  c.fx *= factor;
  c.fy *= factor;
  c.cx = (c.cx + 0.5) * factor - 0.5;
  c.cy = (c.cy + 0.5) * factor - 0.5;
  s.render.spp = spp;
  return s;
}

}  // namespace stepover::render::testing
