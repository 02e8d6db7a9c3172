// A yawed box (30 deg) is measured as well as an aligned one (issue 4): length >= width
// and each dimension within 3 mm.
#include <cmath>

#include <gtest/gtest.h>

#include "tests/pipeline/robust_test_util.h"

namespace stepover::pipeline {
namespace {
namespace robust_yaw_test {

TEST(RobustYaw, Yawed30DegBoxWithin3mm) {
  render::Scene s = testing::LoadRepoScene("paper_box", 4);
  s.boxes.at(0).yaw = 30.0;
  const render::StereoPair pair = testing::Render(s);
  const testing::TruthBox t = testing::TruthOf(pair);
  const Measurement m = MeasureRobust(testing::InputFromPair(pair), RobustOptions{});
  ASSERT_EQ(m.obstacles.size(), 1u) << m.reason;
  const Obstacle& o = m.obstacles[0];
  EXPECT_GE(o.length, o.width);
  EXPECT_NEAR(o.length, t.length, 0.003);
  EXPECT_NEAR(o.width, t.width, 0.003);
  EXPECT_NEAR(o.height, t.height, 0.003);
  // The footprint turns with the box: its extent along the walk is the truth's.
  EXPECT_NEAR(o.extent_along_walk, pair.truth.at("boxes").at(0).at("extent_along_walk").get<double>(), 0.004);
}

}  // namespace robust_yaw_test
}  // namespace
}  // namespace stepover::pipeline
