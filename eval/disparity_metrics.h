#pragma once
// Dense disparity scoring as the Middlebury stereo SDK (MiddEval3 `evaldisp`) and the
// KITTI 2015 devkit (D1) do it, for real data with ground truth and for our renders.
//
// Conventions (shared/data/real/SOURCES.md, contract):
// - Disparity d = x_left - x_right, in pixels of the evaluated image, CV_32FC1.
// - Estimate: a pixel is *covered* (valid) when its disparity is finite (and >= 0
//   unless `negative_is_invalid` is off); inf / NaN / negative = no estimate (a hole).
// - Ground truth: a pixel is *known* when finite; LoadGroundTruthDisparity turns each
//   dataset's "unknown" marker (0 in the integer PNG/PGM files, inf in PFM) into inf.
// - Mask (optional, CV_8UC1 of the same size): a pixel is evaluated where
//   mask >= mask_threshold. Middlebury's mask0nocc.png holds 255 = non-occluded,
//   128 = occluded, 0 = invalid, so the default threshold 255 scores non-occluded
//   pixels and 128 scores "all" (non-occluded + occluded).
//
// The evaluated set E = known GT and in the mask; C = covered pixels of E. As the SDK:
//   bad_valid[t] = |{p in C : |d - gt| > t}| / |C|      ("bad t" over covered pixels)
//   bad_all[t]   = (|{p in C : |d - gt| > t}| + |E \ C|) / |E|   (holes counted bad; the
//                  SDK's "total bad"; our invalid_pct is its "invalid")
//   avgerr, rms, A50/A90/A95/A99 (error quantiles): over C (the SDK computes avgerr
//                  over n - invalid since 10/2014)
//   coverage = |C| / |E|
//   d1_valid / d1_all: KITTI's outlier rate, |d - gt| > 3 px AND > 5 % of gt, over C /
//                  over E with holes counted as outliers (the devkit interpolates holes
//                  instead; we do not, so d1_all is pessimistic for sparse maps).
// All percentages are in percent (0..100). With |C| = 0 the over-C numbers are NaN.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

namespace stepover::eval {

struct EvalDispOptions {
  // Error thresholds (px) of the bad-t rates; the SDK's 0.5, 1, 2, 4.
  std::vector<double> bad_thresholds = {0.5, 1.0, 2.0, 4.0};
  // Evaluate where mask >= this (255: Middlebury non-occluded; 128: all with GT).
  int mask_threshold = 255;
  // Negative estimates are holes (the common "-1 = invalid" marker).
  bool negative_is_invalid = true;
  // If > 0, covered estimates are clipped to [0, max_disparity] first (the SDK clips
  // to the scene's ndisp); 0 = no clipping.
  double max_disparity = 0;
  // KITTI D1 outlier: error > d1_abs px and > d1_rel * gt.
  double d1_abs = 3.0;
  double d1_rel = 0.05;
  void Check() const;  // thresholds > 0, mask_threshold in 1..255, d1 >= 0
};

struct DisparityMetrics {
  long total_pixels = 0;  // image size
  long evaluated = 0;     // |E|: known GT inside the mask
  long covered = 0;       // |C|
  double coverage = 0;    // |C| / |E| (0..1)
  double invalid_pct = 0; // 100 |E \ C| / |E|
  std::vector<double> thresholds;  // as EvalDispOptions::bad_thresholds
  std::vector<double> bad_valid;   // percent of C, per threshold
  std::vector<double> bad_all;     // percent of E, holes counted bad, per threshold
  double avgerr = 0, rms = 0;      // px, over C
  double a50 = 0, a90 = 0, a95 = 0, a99 = 0;  // px, error quantiles over C
  double d1_valid = 0, d1_all = 0;            // percent
  double ms = 0;                               // time of the evaluation

  // bad_valid / bad_all at threshold t (one of `thresholds`); NaN if absent.
  double BadValid(double t) const;
  double BadAll(double t) const;
};

// Scores `disp` against `gt` (both CV_32FC1, same size; other depths are converted).
// InputError on a size mismatch or a mask that is not 8-bit single channel.
DisparityMetrics EvaluateDisparity(const cv::Mat& disp, const cv::Mat& gt, const cv::Mat& mask = {},
                                   const EvalDispOptions& options = {});

// {"evaluated":..,"covered":..,"coverage":..,"invalid_pct":..,"bad":{"0.5":{"valid":..,"all":..},..},
//  "avgerr":..,"rms":..,"A50":..,"A90":..,"A95":..,"A99":..,"d1_valid":..,"d1_all":..,...}
// NaN values are written as null.
nlohmann::json ToJson(const DisparityMetrics& m);

// Ground truth (or an estimate) as CV_32FC1 disparity in pixels, inf = unknown:
// - .pfm: Middlebury PFM (little/big endian by the scale's sign, bottom-to-top rows);
//   inf stays unknown; `scale` ignored.
// - .png/.pgm/.ppm (8- or 16-bit integer): value / scale, 0 = unknown. scale > 0 is
//   the dataset's factor (Middlebury 2001 tsukuba 16, other 2001 scenes 8, 2003 4,
//   2005/2006 third-size 3, KITTI 256); scale = 0 infers it from the path's dataset
//   folder (middlebury2001 / middlebury2003 / middlebury2005_2006_thirdsize, as in
//   shared/data/real) and throws InputError when it cannot.
cv::Mat LoadGroundTruthDisparity(const std::string& path, double scale = 0);

// The scale factor LoadGroundTruthDisparity would infer for an integer GT file, or 0.
double InferGroundTruthScale(const std::string& path);

// An evaluation mask (e.g. mask0nocc.png) as CV_8UC1; InputError if unreadable.
cv::Mat LoadEvalMask(const std::string& path);

}  // namespace stepover::eval
