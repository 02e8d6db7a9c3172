// The Middlebury SDK metrics and KITTI D1 on a hand-computed case, the ground-truth
// loaders' conventions on the real files, and `stepover evaldisp` end to end.
#include "eval/disparity_metrics.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <sys/wait.h>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "tests/run_stepover.h"

namespace stepover::eval {
namespace {
namespace disparity_metrics_test {

constexpr float kInf = std::numeric_limits<float>::infinity();
const std::string kData = STEPOVER_REAL_DATA;

// gt:   10   10   10   10        disp: 10.2  11.5  13   inf
//       20   20  inf   20              20    15     5   -1
// mask: 255 everywhere except (1,3) = 128 (occluded).
// Evaluated (mask >= 255, known GT): 6 pixels; covered 5 (the inf is a hole);
// errors 0.2, 1.5, 3, 0, 5.
struct Case {
  cv::Mat gt = (cv::Mat_<float>(2, 4) << 10, 10, 10, 10, 20, 20, kInf, 20);
  cv::Mat disp = (cv::Mat_<float>(2, 4) << 10.2f, 11.5f, 13, kInf, 20, 15, 5, -1);
  cv::Mat mask = (cv::Mat_<uint8_t>(2, 4) << 255, 255, 255, 255, 255, 255, 255, 128);
};

TEST(DisparityMetrics, HandComputedCase) {
  Case c;
  const DisparityMetrics m = EvaluateDisparity(c.disp, c.gt, c.mask);
  EXPECT_EQ(m.total_pixels, 8);
  EXPECT_EQ(m.evaluated, 6);
  EXPECT_EQ(m.covered, 5);
  EXPECT_NEAR(m.coverage, 5.0 / 6.0, 1e-12);
  EXPECT_NEAR(m.invalid_pct, 100.0 / 6.0, 1e-9);
  // bad > t over covered: 0.5 -> {1.5, 3, 5}; 1 -> same; 2 -> {3, 5}; 4 -> {5}.
  EXPECT_NEAR(m.BadValid(0.5), 60.0, 1e-9);
  EXPECT_NEAR(m.BadValid(1.0), 60.0, 1e-9);
  EXPECT_NEAR(m.BadValid(2.0), 40.0, 1e-9);
  EXPECT_NEAR(m.BadValid(4.0), 20.0, 1e-9);
  // Over all evaluated pixels with the hole counted bad.
  EXPECT_NEAR(m.BadAll(0.5), 400.0 / 6.0, 1e-9);
  EXPECT_NEAR(m.BadAll(2.0), 50.0, 1e-9);
  EXPECT_NEAR(m.BadAll(4.0), 200.0 / 6.0, 1e-9);
  EXPECT_NEAR(m.avgerr, 9.7 / 5.0, 1e-5);
  EXPECT_NEAR(m.rms, std::sqrt(36.29 / 5.0), 1e-5);
  // Nearest-rank quantiles of {0, 0.2, 1.5, 3, 5}.
  EXPECT_NEAR(m.a50, 1.5, 1e-6);
  EXPECT_NEAR(m.a90, 5.0, 1e-6);
  EXPECT_NEAR(m.a99, 5.0, 1e-6);
  // D1: error > 3 px and > 5 %: only the 5 px error (3 is not > 3).
  EXPECT_NEAR(m.d1_valid, 20.0, 1e-9);
  EXPECT_NEAR(m.d1_all, 200.0 / 6.0, 1e-9);
  EXPECT_TRUE(std::isnan(m.BadValid(3.0)));

  // mask >= 128 adds the occluded pixel, whose -1 is a hole: 7 evaluated, 2 holes.
  EvalDispOptions all;
  all.mask_threshold = 128;
  const DisparityMetrics a = EvaluateDisparity(c.disp, c.gt, c.mask, all);
  EXPECT_EQ(a.evaluated, 7);
  EXPECT_EQ(a.covered, 5);
  EXPECT_NEAR(a.BadAll(2.0), 400.0 / 7.0, 1e-9);
  // No mask is the same as every pixel with GT.
  EXPECT_EQ(EvaluateDisparity(c.disp, c.gt).evaluated, 7);

  // The SDK's clipping to the disparity range [0, 12]: 13 -> 12 (error 2, not > 2),
  // 20 and 15 -> 12 (errors 8): errors 0.2, 1.5, 2, 8, 8.
  EvalDispOptions clip;
  clip.max_disparity = 12;
  const DisparityMetrics k = EvaluateDisparity(c.disp, c.gt, c.mask, clip);
  EXPECT_NEAR(k.BadValid(2.0), 40.0, 1e-9);
  EXPECT_NEAR(k.BadValid(1.0), 80.0, 1e-9);
  EXPECT_NEAR(k.avgerr, 19.7 / 5.0, 1e-5);

  const nlohmann::json j = ToJson(m);
  EXPECT_NEAR(j["bad"]["2"]["valid"].get<double>(), 40.0, 1e-9);
  EXPECT_NEAR(j["bad"]["0.5"]["all"].get<double>(), 400.0 / 6.0, 1e-9);
  EXPECT_EQ(j["covered"].get<long>(), 5);
}

TEST(DisparityMetrics, BadInput) {
  Case c;
  EXPECT_THROW(EvaluateDisparity(c.disp, cv::Mat(3, 4, CV_32F, cv::Scalar(1))), InputError);
  EXPECT_THROW(EvaluateDisparity(c.disp, c.gt, cv::Mat(2, 4, CV_16U, cv::Scalar(255))), InputError);
  EXPECT_THROW(LoadGroundTruthDisparity("/nonexistent/disp.png"), InputError);  // no scale inferable
  EXPECT_THROW(LoadGroundTruthDisparity("/nonexistent/disp.pfm"), InputError);
}

TEST(DisparityMetrics, GroundTruthConventions) {
  EXPECT_EQ(InferGroundTruthScale(kData + "/middlebury2001/tsukuba/truedisp.row3.col3.pgm"), 16);
  EXPECT_EQ(InferGroundTruthScale(kData + "/middlebury2001/venus/disp2.pgm"), 8);
  EXPECT_EQ(InferGroundTruthScale(kData + "/middlebury2003/teddy/disp2.png"), 4);
  EXPECT_EQ(InferGroundTruthScale(kData + "/middlebury2005_2006_thirdsize/Art/disp1.png"), 3);

  // 2003 Teddy: x4, 0 = unknown, range 0.25..63.75 px; .pgm and .png identical.
  const cv::Mat png = LoadGroundTruthDisparity(kData + "/middlebury2003/teddy/disp2.png");
  const cv::Mat pgm = LoadGroundTruthDisparity(kData + "/middlebury2003/teddy/disp2.pgm");
  ASSERT_EQ(png.size(), cv::Size(450, 375));
  const cv::Mat known = png < kInf;
  EXPECT_GT(cv::countNonZero(known), 0.9 * png.total());
  EXPECT_LT(cv::countNonZero(known), static_cast<int>(png.total()));  // some unknown pixels
  double lo, hi;
  cv::minMaxLoc(png, &lo, &hi, nullptr, nullptr, known);
  EXPECT_GE(lo, 0.25);
  EXPECT_LE(hi, 63.75);
  EXPECT_EQ(cv::countNonZero(png != pgm), 0);

  // Tsukuba: x16, 80..224 -> 5..14 px with an unknown border.
  const cv::Mat ts = LoadGroundTruthDisparity(kData + "/middlebury2001/tsukuba/truedisp.row3.col3.pgm");
  cv::minMaxLoc(ts, &lo, &hi, nullptr, nullptr, ts < kInf);
  EXPECT_NEAR(lo, 5.0, 1e-6);
  EXPECT_NEAR(hi, 14.0, 1e-6);
  EXPECT_FALSE(std::isfinite(ts.at<float>(0, 0)));

  // 2014 Teddy PFM: inf = unknown, bottom-to-top rows handled by ReadPfm; within ndisp 64.
  const cv::Mat q = LoadGroundTruthDisparity(kData + "/middlebury2014_MiddEval3_trainingQ/Teddy/disp0GT.pfm");
  ASSERT_EQ(q.size(), cv::Size(450, 375));
  cv::minMaxLoc(q, &lo, &hi, nullptr, nullptr, q < kInf);
  EXPECT_GT(lo, 0.0);
  EXPECT_LT(hi, 64.0);
  EXPECT_GT(cv::countNonZero(q == kInf), 0);
}

TEST(DisparityMetrics, TeddyGroundTruthAgainstItselfIsPerfect) {
  const cv::Mat gt = LoadGroundTruthDisparity(kData + "/middlebury2003/teddy/disp2.png");
  const DisparityMetrics m = EvaluateDisparity(gt, gt);
  EXPECT_EQ(m.evaluated, cv::countNonZero(gt < kInf));
  EXPECT_EQ(m.covered, m.evaluated);
  for (size_t i = 0; i < m.thresholds.size(); ++i) {
    EXPECT_EQ(m.bad_valid[i], 0.0);
    EXPECT_EQ(m.bad_all[i], 0.0);
  }
  EXPECT_EQ(m.avgerr, 0.0);
  EXPECT_EQ(m.d1_all, 0.0);
  // One quarter-pixel step everywhere: every pixel bad at 0.2 px, none at 0.5.
  EvalDispOptions o;
  o.bad_thresholds = {0.2, 0.5};
  const DisparityMetrics s = EvaluateDisparity(gt + 0.25f, gt, {}, o);
  EXPECT_NEAR(s.BadValid(0.2), 100.0, 1e-9);
  EXPECT_NEAR(s.BadValid(0.5), 0.0, 1e-9);
  EXPECT_NEAR(s.avgerr, 0.25, 1e-6);
}

using test_util::RunStepover;

TEST(DisparityMetrics, EvaldispCommand) {
  const std::string teddy = kData + "/middlebury2003/teddy/disp2.png";
  int rc = -1;
  const std::string out = RunStepover("evaldisp " + teddy + " " + teddy, &rc);
  ASSERT_EQ(rc, 0) << out;
  const nlohmann::json j = nlohmann::json::parse(out);
  EXPECT_EQ(j["bad"]["2"]["all"].get<double>(), 0.0);
  EXPECT_EQ(j["coverage"].get<double>(), 1.0);
  // The 2014 Teddy GT scored against itself on non-occluded pixels, as a table.
  const std::string q = kData + "/middlebury2014_MiddEval3_trainingQ/Teddy/";
  const std::string table = RunStepover("evaldisp " + q + "disp0GT.pfm " + q + "disp0GT.pfm --mask " + q + "mask0nocc.png --table", &rc);
  EXPECT_EQ(rc, 0);
  EXPECT_NE(table.find("coverage 100.00 %"), std::string::npos) << table;
  // Size mismatch (tsukuba vs teddy) is bad input: exit 2.
  RunStepover("evaldisp " + kData + "/middlebury2001/tsukuba/truedisp.row3.col3.pgm " + teddy, &rc);
  EXPECT_EQ(rc, 2);
  RunStepover("evaldisp /nonexistent.pfm " + teddy, &rc);
  EXPECT_EQ(rc, 2);
}

}  // namespace disparity_metrics_test
}  // namespace
}  // namespace stepover::eval
