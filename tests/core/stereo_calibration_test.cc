// Calibration on OpenCV's real stereo chessboard set (Bouguet's 5th example) against
// the Bouguet toolbox's published result (shared/data/real/SOURCES.md).
#include "core/stereo_calibration.h"

#include "core/error.h"
#include "core/rectify.h"

#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace stepover::pipeline {
namespace {
namespace stereo_calibration_test {

std::vector<std::string> Glob(const std::string& pattern) {
  std::vector<cv::String> out;
  cv::glob(pattern, out, false);
  return {out.begin(), out.end()};
}

TEST(StereoCalibration, BouguetReference) {
  const std::string dir = std::string(STEPOVER_REAL_DATA) + "/opencv_stereo_chessboard";
  const auto left = Glob(dir + "/left*.jpg"), right = Glob(dir + "/right*.jpg");
  ASSERT_EQ(left.size(), 13u);
  ASSERT_EQ(right.size(), 13u);
  StereoCalibrationOptions o;
  o.board = cv::Size(9, 6);
  o.square = 0.03;
  const StereoCalibrationResult r = CalibrateStereo(left, right, o);
  const StereoCalib& c = r.calib;
  // Bouguet: left fc 533.5, cc (341.6, 235.2); right fc (536.8, 536.5);
  // T (-99.80, 1.12, 0.05) mm.
  EXPECT_NEAR(c.K1(0, 0), 533.5, 0.01 * 533.5);
  EXPECT_NEAR(c.K1(1, 1), 533.5, 0.01 * 533.5);
  EXPECT_NEAR(c.K2(0, 0), 536.8, 0.01 * 536.8);
  EXPECT_NEAR(c.K2(1, 1), 536.5, 0.01 * 536.5);
  EXPECT_NEAR(c.K1(0, 2), 341.6, 5.0);
  EXPECT_NEAR(c.K1(1, 2), 235.2, 5.0);
  const double baseline_mm = cv::norm(c.T) * 1000.0;
  EXPECT_NEAR(baseline_mm, 99.8, 0.01 * 99.8);
  EXPECT_LT(c.T[0], 0.0);  // right camera on the left camera's +x: X_right = R X_left + T
  EXPECT_LT(r.rms, 0.5);
  EXPECT_GE(r.pairs_used, 10);
  // The rectified rig: principal points equal (CALIB_ZERO_DISPARITY), baseline kept.
  EXPECT_NEAR(c.doffs(), 0.0, 1e-6);
  EXPECT_NEAR(c.baseline() * 1000.0, baseline_mm, 1e-6 * baseline_mm + 1e-6);
  for (const auto& p : r.pairs)
    if (!p.used) {
      EXPECT_FALSE(p.reason.empty()) << p.left;
    }
  std::printf("rms %.4f px (left %.4f, right %.4f), %d/%zu pairs; left f (%.2f, %.2f) c (%.2f, %.2f); right f "
              "(%.2f, %.2f) c (%.2f, %.2f); T (%.3f, %.3f, %.3f) mm\n",
              r.rms, r.rms_left, r.rms_right, r.pairs_used, r.pairs.size(), c.K1(0, 0), c.K1(1, 1), c.K1(0, 2),
              c.K1(1, 2), c.K2(0, 0), c.K2(1, 1), c.K2(0, 2), c.K2(1, 2), c.T[0] * 1e3, c.T[1] * 1e3, c.T[2] * 1e3);

  // Calibrate -> rectify on the real pairs: the board's corners land on the same rows
  // of the rectified left and right images (the rig's epipolar geometry is right).
  double worst_mean = 0;
  int checked = 0;
  for (size_t i = 0; i < left.size(); ++i) {
    if (!r.pairs[i].used) continue;
    const RectifiedPair rp = Rectify(cv::imread(left[i], cv::IMREAD_GRAYSCALE),
                                     cv::imread(right[i], cv::IMREAD_GRAYSCALE), c);
    std::vector<cv::Point2f> cl, cr;
    if (!cv::findChessboardCorners(rp.left, o.board, cl) || !cv::findChessboardCorners(rp.right, o.board, cr)) continue;
    cv::cornerSubPix(rp.left, cl, cv::Size(11, 11), cv::Size(-1, -1), {3, 30, 0.01});
    cv::cornerSubPix(rp.right, cr, cv::Size(11, 11), cv::Size(-1, -1), {3, 30, 0.01});
    double sum = 0;
    for (size_t k = 0; k < cl.size(); ++k) sum += std::abs(cl[k].y - cr[k].y);
    worst_mean = std::max(worst_mean, sum / cl.size());
    ++checked;
  }
  std::printf("rectified chessboards: %d pairs, worst mean row error %.3f px\n", checked, worst_mean);
  EXPECT_GE(checked, 8);
  EXPECT_LT(worst_mean, 0.5);
}

TEST(StereoCalibration, RejectsPairsWithoutBoardAndTooFewPairs) {
  const std::string dir = std::string(STEPOVER_REAL_DATA) + "/opencv_stereo_chessboard";
  std::vector<cv::Mat> l(3, cv::Mat(480, 640, CV_8UC1, cv::Scalar(128))), r = l;
  EXPECT_THROW(CalibrateStereo(l, r, {"a", "b", "c"}), InputError);
  EXPECT_THROW(CalibrateStereo(std::vector<std::string>{dir + "/left01.jpg"}, std::vector<std::string>{}),
               InputError);
}

// `stepover calibrate` writes a calib.yml that ReadCalibYml accepts, with the same rig.
TEST(StereoCalibration, CalibrateCommand) {
  const std::string dir = std::string(STEPOVER_REAL_DATA) + "/opencv_stereo_chessboard";
  const char* tmp = std::getenv("STEPOVER_TEST_TMP");
  const std::string out = std::string(tmp ? tmp : "/tmp") + "/calibrate_cmd_calib.yml";
  const std::string cmd = std::string(STEPOVER_BINARY) + " calibrate '" + dir + "/left*.jpg' '" + dir +
                          "/right*.jpg' --board 9x6 --square 0.03 --out " + out + " > /dev/null 2>&1";
  ASSERT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 0);
  const StereoCalib c = ReadCalibYml(out);
  EXPECT_NEAR(c.K1(0, 0), 533.5, 0.01 * 533.5);
  EXPECT_NEAR(cv::norm(c.T) * 1000.0, 99.8, 0.01 * 99.8);
  EXPECT_FALSE(c.IsRectified());  // distortion and R1/R2 from the real rig
  // Bad board spec and a glob matching nothing: exit 2.
  const std::string bad = std::string(STEPOVER_BINARY) + " calibrate '" + dir + "/left*.jpg' '" + dir +
                          "/right*.jpg' --board 9by6 --out " + out + " > /dev/null 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(bad.c_str())), 2);
  const std::string none = std::string(STEPOVER_BINARY) + " calibrate '" + dir + "/nothing*.jpg' '" + dir +
                           "/right*.jpg' --out " + out + " > /dev/null 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(none.c_str())), 2);
}

}  // namespace stereo_calibration_test
}  // namespace
}  // namespace stepover::pipeline
