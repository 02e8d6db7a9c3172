// The paper's region-growing matcher against OpenCV SGBM_3WAY (block 5) on every
// Middlebury 2014 trainingQ scene present, non-occluded pixels (issue 6): its bad-2
// over the pixels it covers must be no worse, in the same run.
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "eval/real_data.h"

namespace stepover::eval {
namespace {

TEST(RealMatchers, GrowNoWorseThanSgbmOnMiddlebury2014Q) {
  const auto pairs = ListRealPairs(STEPOVER_REAL_DATA, "middlebury2014Q");
  ASSERT_EQ(pairs.size(), 12u) << "expected all 12 trainingQ scenes in " << STEPOVER_REAL_DATA;
  RealEvalOptions o;
  o.methods = {"grow", "opencv-sgbm"};
  o.progress = false;
  const auto results = EvaluateRealPairs(pairs, o);
  double grow_bad = 0, sgbm_bad = 0, grow_cov = 0, sgbm_cov = 0, sgbm_all = 0;
  for (const auto& r : results) {
    const auto& g = r.scores.at("grow").metrics;
    const auto& s = r.scores.at("opencv-sgbm").metrics;
    std::printf("%-11s grow bad-2 %6.2f %% (cov %5.1f %%, %5.0f ms)  sgbm bad-2 %6.2f %% (all %6.2f %%, cov %5.1f %%)\n",
                r.pair.scene.c_str(), g.BadValid(2), 100 * g.coverage, r.scores.at("grow").ms, s.BadValid(2),
                s.BadAll(2), 100 * s.coverage);
    grow_bad += g.BadValid(2) / results.size();
    sgbm_bad += s.BadValid(2) / results.size();
    sgbm_all += s.BadAll(2) / results.size();
    grow_cov += g.coverage / results.size();
    sgbm_cov += s.coverage / results.size();
    // Each scene: the grower is a real dense matcher, not a handful of safe pixels.
    EXPECT_GT(g.coverage, 0.25) << r.pair.scene;
    EXPECT_LT(g.BadValid(2), 15.0) << r.pair.scene;
  }
  std::printf("mean: grow bad-2 %.2f %% of covered (coverage %.1f %%); opencv-sgbm %.2f %% of covered, %.2f %% all "
              "(coverage %.1f %%)\n",
              grow_bad, 100 * grow_cov, sgbm_bad, sgbm_all, 100 * sgbm_cov);
  EXPECT_LE(grow_bad, sgbm_bad);
  // The reference matches the measurement (9.9 % covered, 23.4 % all) closely.
  EXPECT_NEAR(sgbm_bad, 9.9, 1.5);
  EXPECT_NEAR(sgbm_all, 23.4, 2.0);
}

}  // namespace
}  // namespace stepover::eval
