#pragma once
// The real-data benchmark (issue 6): the project's dense matchers scored on real
// stereo pairs with ground truth (Middlebury 2014 trainingQ, 2003, ETH3D two-view, in
// shared/data/real; conventions in its SOURCES.md), and the stereo calibration scored
// on OpenCV's chessboard set against Bouguet's published result. `stepover eval-real`
// writes the Markdown report.
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/stereo_calibration.h"
#include "eval/disparity_metrics.h"

namespace stepover::eval {

struct RealPair {
  std::string dataset;  // "middlebury2014Q", "middlebury2003", "eth3d", "middlebury2005_06", "middlebury2001"
  std::string scene;    // folder name, e.g. "Adirondack"
  std::string left, right, gt, mask;  // files; mask empty when the dataset has none
  double gt_scale = 0;  // integer GT scale (0 for PFM)
  int ndisp = 0;        // search range [0, ndisp): calib.txt's ndisp (Middlebury 2014),
                        // 64 for 2003 (GT <= 63.75) and ETH3D (calib says ndisp = width; GT < 64)
};

// The pairs present under `data_dir` for `datasets` (comma list of "middlebury2014Q",
// "middlebury2003", "middlebury2005_06", "middlebury2001", "eth3d", or "all"), in that
// order, scenes sorted by name. Missing folders are skipped.
std::vector<RealPair> ListRealPairs(const std::string& data_dir, const std::string& datasets = "all");

struct LoadedRealPair {
  cv::Mat left, right;  // CV_8UC3 BGR
  cv::Mat gt;           // CV_32F, inf = unknown
  cv::Mat mask;         // CV_8U, 255 = non-occluded; all 255 where the dataset has no mask
                        // (2003's disp2 has 0 = unknown, ETH3D has inf = unknown)
};
LoadedRealPair LoadRealPair(const RealPair& pair);

struct MatcherScore {
  DisparityMetrics metrics;  // non-occluded pixels (mask >= 255)
  double ms = 0;             // matching time
  nlohmann::json figures;
};

struct RealPairResult {
  RealPair pair;
  std::map<std::string, MatcherScore> scores;  // by method
};

struct RealEvalOptions {
  // Methods of eval/real_stereo.h, in report column order.
  std::vector<std::string> methods = {"grow", "opencv-sgbm", "sgbm"};
  int block_size = 5;   // SGBM block
  bool progress = true; // progress on stderr
  void Check() const;   // InputError naming --methods on none or an unknown one
};

std::vector<RealPairResult> EvaluateRealPairs(const std::vector<RealPair>& pairs, const RealEvalOptions& options);

// Bouguet's reference for OpenCV's stereo chessboard set (SOURCES.md).
struct CalibrationReference {
  double left_fx = 533.5, left_fy = 533.5, left_cx = 341.6, left_cy = 235.2;
  double right_fx = 536.8, right_fy = 536.5, right_cx = 326.3, right_cy = 250.1;
  double tx_mm = -99.80198, ty_mm = 1.12443, tz_mm = 0.05041;
};

// Calibrates from data_dir/opencv_stereo_chessboard (9x6, 30 mm). InputError if absent.
StereoCalibrationResult CalibrateChessboardSet(const std::string& data_dir);

// Markdown: per pair both matchers' bad-2 (non-occluded, over covered and over all),
// avgerr, coverage and ms side by side, means per dataset, the calibration against
// the reference, and the machine (`environment_md`).
std::string RealReportMarkdown(const std::vector<RealPairResult>& results, const RealEvalOptions& options,
                               const StereoCalibrationResult* calibration,
                               const std::string& environment_md);

// The same as JSON (per pair, per method: ToJson(metrics), ms, figures).
nlohmann::json RealResultsToJson(const std::vector<RealPairResult>& results,
                                 const StereoCalibrationResult* calibration);

}  // namespace stepover::eval
