// The paper's region-growing matcher against OpenCV SGBM_3WAY (block 5) on every
// Middlebury 2014 trainingQ scene present, non-occluded pixels (issue 6): its bad-2
// over the pixels it covers must be no worse, in the same run; and it covers at least
// 70 % at no more than 9.9 % bad-2 (issue 11). OpenCV's peers (issue 11) on three scenes.
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "core/image_io.h"
#include "eval/real_data.h"
#include "eval/real_stereo.h"
#include "tests/run_stepover.h"

namespace stepover::eval {
namespace {
namespace real_matchers_test {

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
    // The full-frame settings trade error for coverage on the hardest scenes (Shelves
    // 17.3 %, Playtable 15.3 % at 66 % and 74 % coverage; SGBM: 20.4 %, 10.1 %).
    EXPECT_GT(g.coverage, 0.5) << r.pair.scene;
    EXPECT_LT(g.BadValid(2), 20.0) << r.pair.scene;
    EXPECT_LT(g.BadAll(2), s.BadAll(2) + 25.0) << r.pair.scene;
  }
  std::printf("mean: grow bad-2 %.2f %% of covered (coverage %.1f %%); opencv-sgbm %.2f %% of covered, %.2f %% all "
              "(coverage %.1f %%)\n",
              grow_bad, 100 * grow_cov, sgbm_bad, sgbm_all, 100 * sgbm_cov);
  EXPECT_LE(grow_bad, sgbm_bad);
  // Issue 11: the full-frame grower covers the image (was 50 %) at the reference's error.
  EXPECT_GE(grow_cov, 0.70);
  EXPECT_LE(grow_bad, 9.9);
  // The reference matches the measurement (9.9 % covered, 23.4 % all) closely.
  EXPECT_NEAR(sgbm_bad, 9.9, 1.5);
  EXPECT_NEAR(sgbm_all, 23.4, 2.0);
}

// The OpenCV peers of eval-real on three scenes: SGBM + WLS fills what SGBM leaves
// (more coverage, fewer bad pixels over all); QuasiDenseStereo grows from its seeds over
// most of the frame, with more errors than our grower (issue 11: 24 % at 80 %).
TEST(RealMatchers, OpenCvPeersOnThreeScenes) {
  std::vector<RealPair> pairs;
  for (const auto& p : ListRealPairs(STEPOVER_REAL_DATA, "middlebury2014Q"))
    if (p.scene == "Motorcycle" || p.scene == "Teddy" || p.scene == "Recycle") pairs.push_back(p);
  ASSERT_EQ(pairs.size(), 3u);
  RealEvalOptions o;
  o.methods = {"opencv-sgbm", "opencv-sgbm-wls", "opencv-qds"};
  o.progress = false;
  for (const auto& r : EvaluateRealPairs(pairs, o)) {
    const auto& s = r.scores.at("opencv-sgbm").metrics;
    const auto& w = r.scores.at("opencv-sgbm-wls").metrics;
    const auto& q = r.scores.at("opencv-qds").metrics;
    std::printf("%-11s sgbm %5.1f %% all (cov %5.1f)  wls %5.1f %% all (cov %5.1f)  qds %5.1f %% cov, %5.1f %% all "
                "(cov %5.1f)\n",
                r.pair.scene.c_str(), s.BadAll(2), 100 * s.coverage, w.BadAll(2), 100 * w.coverage, q.BadValid(2),
                q.BadAll(2), 100 * q.coverage);
    EXPECT_GT(w.coverage, s.coverage) << r.pair.scene;
    EXPECT_GT(w.coverage, 0.85) << r.pair.scene;
    EXPECT_LT(w.BadAll(2), s.BadAll(2) + 1.0) << r.pair.scene;
    EXPECT_GT(q.coverage, 0.6) << r.pair.scene;
    EXPECT_LT(q.BadValid(2), 40.0) << r.pair.scene;
    EXPECT_GT(r.scores.at("opencv-qds").figures["seeds"].get<int>(), 50) << r.pair.scene;
  }
}

using test_util::RunStepover;

// `stepover stereo` (calib.txt gives ndisp) then `stepover evaldisp` reproduce the
// library's numbers on 2014 Teddy.
TEST(RealMatchers, StereoThenEvaldispCommands) {
  const std::string q = std::string(STEPOVER_REAL_DATA) + "/middlebury2014_MiddEval3_trainingQ/Teddy/";
  const char* tmp = std::getenv("STEPOVER_TEST_TMP");
  const std::string out = std::string(tmp ? tmp : "/tmp") + "/eval_real_teddy_sgbm.pfm";
  int rc = -1;
  RunStepover("stereo " + q + "im0.png " + q + "im1.png --calib " + q + "calib.txt --method opencv-sgbm --out " + out,
              &rc);
  ASSERT_EQ(rc, 0);
  const std::string js = RunStepover("evaldisp " + out + " " + q + "disp0GT.pfm --mask " + q + "mask0nocc.png", &rc);
  ASSERT_EQ(rc, 0) << js;
  const nlohmann::json j = nlohmann::json::parse(js);

  const auto pairs = ListRealPairs(STEPOVER_REAL_DATA, "middlebury2014Q");
  const RealPair* teddy = nullptr;
  for (const auto& p : pairs)
    if (p.scene == "Teddy") teddy = &p;
  ASSERT_NE(teddy, nullptr);
  EXPECT_EQ(teddy->ndisp, 64);
  const LoadedRealPair l = LoadRealPair(*teddy);
  StereoMatcherOptions o;
  o.method = "opencv-sgbm";
  o.ndisp = teddy->ndisp;
  const cv::Mat lib = RunStereoMatcher(l.left, l.right, o).disparity;
  const DisparityMetrics m = EvaluateDisparity(lib, l.gt, l.mask);
  EXPECT_NEAR(j["bad"]["2"]["valid"].get<double>(), m.BadValid(2), 1e-9);
  EXPECT_NEAR(j["coverage"].get<double>(), m.coverage, 1e-12);
  EXPECT_EQ(j["evaluated"].get<long>(), m.evaluated);
  // The PFM round trip: the same disparities, inf where the library has no match.
  const cv::Mat d = ReadPfm(out);
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_EQ(cv::countNonZero((d == inf) != (lib == inf)), 0);
  EXPECT_GT(cv::countNonZero(d == inf), 0);
  cv::Mat a = d.clone(), b = lib.clone();
  a.setTo(0, d == inf);
  b.setTo(0, lib == inf);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  // Bad input is exit 2.
  RunStepover("stereo " + q + "im0.png " + q + "im1.png --calib " + q + "calib.txt --method nope --out " + out, &rc);
  EXPECT_EQ(rc, 2);
  RunStepover("stereo " + q + "im0.png " + q + "im1.png --calib " + q + "disp0GT.pfm --out " + out, &rc);
  EXPECT_EQ(rc, 2);
}

}  // namespace real_matchers_test
}  // namespace
}  // namespace stepover::eval
