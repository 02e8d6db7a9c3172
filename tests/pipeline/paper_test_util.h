#pragma once
// Scenes rendered inside the paper-pipeline tests, and the measures they compare.
// "Clean" paper_box: scenes/paper_box.json with the sensor noise off (read_sigma 0,
// full_well 0) and 64 samples per pixel: the box's texture is weak (about +/-2 grey
// levels), and at the scene's 4 spp its sub-pixel speckle leaves Monte Carlo noise that
// differs between the two views and dominates it.
#include <cmath>
#include <string>

#include <opencv2/core.hpp>

#include "pipeline/stereo_input.h"
#include "render/scene.h"
#include "render/stereo_pair.h"
#include "tests/render_cache.h"

namespace stepover::pipeline::paper_testing {

inline render::Scene LoadTestScene(const std::string& name) {
  return render::LoadScene(std::string(STEPOVER_SOURCE_DIR) + "/scenes/" + name + ".json");
}

inline render::Scene CleanPaperBox() {
  render::Scene s = LoadTestScene("paper_box");
  s.sensor.read_sigma = 0.0;
  s.sensor.full_well = 0.0;
  s.render.spp = 64;
  return s;
}

// Rendered in the test, or read from the shared render cache (tests/render_cache.h).
inline render::StereoPair Render(const render::Scene& scene) { return stepover::testing::RenderForTest(scene); }

// The clean pair, rendered once per test binary.
inline const render::StereoPair& CleanPaperBoxPair() {
  static const render::StereoPair pair = Render(CleanPaperBox());
  return pair;
}

inline StereoInput ToInput(const render::StereoPair& pair) {
  return MakeStereoInput(pair.left, pair.right, pair.calib, "(rendered)");
}

// Box k's ground-truth mask (mask_left == k) as CV_8U 255.
inline cv::Mat GtMask(const cv::Mat& mask16, int k = 1) {
  cv::Mat m = (mask16 == k);
  return m;
}

inline double IoU(const cv::Mat& a, const cv::Mat& b) {
  const double i = cv::countNonZero(a & b), u = cv::countNonZero(a | b);
  return u > 0 ? i / u : 0.0;
}

}  // namespace stepover::pipeline::paper_testing
