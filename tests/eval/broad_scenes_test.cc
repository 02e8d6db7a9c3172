// The robust method on broad-sweep scenes the tune half showed failing, rendered from
// scenes/sweeps/broad.json exactly as the sweep draws them (tune half: what was chosen
// on them is a fix there, not a result; the test half reports it).
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "eval/sweep.h"
#include "pipeline/robust/robust_method.h"
#include "pipeline/stereo_input.h"
#include "tests/render_cache.h"

namespace stepover::eval {
namespace {

render::StereoPair RenderBroad(const std::string& name) {
  const Sweep sweep = LoadSweep(std::string(STEPOVER_SOURCE_DIR) + "/scenes/sweeps/broad.json");
  for (int i = 0; i < sweep.NumScenes(); ++i) {
    const SweepItem item = ExpandItem(sweep, i);
    if (item.name == name) return stepover::testing::RenderForTest(BuildScene(sweep, item));
  }
  ADD_FAILURE() << "no scene " << name << " in broad.json";
  return {};
}

// broad_0_r286: a plain grey box on a dark checker floor, 4 DN read noise. The HSI
// segmentation takes the floor around the box, and the fit to it grows to 0.66 x 0.64 m
// for 0.21 x 0.19 m. Its outline stays tens of px from most of the region's (a fit
// that misses the evidence, not a shadow along one side): each extent's sigma must say so
// (outline_sigma), about 5 cm here, where without that term it is a few mm.
TEST(BroadScenes, AnUnexplainedOutlineIsInTheSigma) {
  const render::StereoPair pair = RenderBroad("broad_0_r286");
  ASSERT_FALSE(pair.left.empty());
  const double length = pair.truth.at("boxes").at(0).at("length").get<double>();
  const pipeline::StereoInput in = pipeline::MakeStereoInput(pair.left, pair.right, pair.calib, "broad_0_r286");
  pipeline::RobustDetails d;
  const pipeline::Measurement m = pipeline::MeasureRobust(in, pipeline::RobustOptions{}, &d);
  ASSERT_EQ(m.obstacles.size(), 1u) << m.reason;
  const pipeline::Obstacle& o = m.obstacles[0];
  EXPECT_EQ(d.region_source, "segmentation");
  EXPECT_GT(o.length - length, 0.2);
  EXPECT_GT(d.box.silhouette_scale_px, 20.0);
  const double excess = std::sqrt(std::pow(d.box.silhouette_scale_px, 2) - std::pow(2.5, 2));
  EXPECT_NEAR(d.box.sigma_outline, excess * d.box.mean_depth / pair.calib.f(), 1e-9);
  EXPECT_GT(d.box.sigma_outline, 0.04);
  EXPECT_GE(*o.sigma_length, d.box.sigma_outline);
  EXPECT_GE(*o.sigma_width, d.box.sigma_outline);

  pipeline::RobustOptions without;
  without.box.outline_sigma = false;
  pipeline::RobustDetails d0;
  const pipeline::Measurement m0 = pipeline::MeasureRobust(in, without, &d0);
  ASSERT_EQ(m0.obstacles.size(), 1u) << m0.reason;
  EXPECT_EQ(d0.box.sigma_outline, 0.0);
  EXPECT_LT(*m0.obstacles[0].sigma_length, 0.01);
}

}  // namespace
}  // namespace stepover::eval
