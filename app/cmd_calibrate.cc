// stepover calibrate LEFT_GLOB RIGHT_GLOB --board 9x6 --square 0.03 --out calib.yml
// Stereo calibration from chessboard pairs (core/stereo_calibration.h). Prints
// the result as JSON on stdout (RMS, per-pair status and reason, intrinsics, T in mm).
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "app/command.h"
#include "core/calib.h"
#include "core/error.h"
#include "core/stereo_calibration.h"
#include "core/threads.h"

namespace stepover::app {
namespace {

std::vector<std::string> GlobSorted(const std::string& pattern, const char* what) {
  std::vector<cv::String> files;
  try {
    cv::glob(pattern, files, false);  // sorted, so pair i is the i-th of each list
  } catch (const cv::Exception&) {
    files.clear();
  }
  if (files.empty()) throw InputError(pattern, what, "a glob matching at least one image");
  return {files.begin(), files.end()};
}

cv::Size ParseBoard(const std::string& s) {
  int w = 0, h = 0;
  char x = 0;
  if (std::sscanf(s.c_str(), "%d%c%d", &w, &x, &h) != 3 || (x != 'x' && x != 'X') || w < 2 || h < 2)
    throw InputError("--board", s, "COLSxROWS inner corners, e.g. 9x6");
  return {w, h};
}

CommandRegistrar reg("calibrate", "Stereo calibration from chessboard image pairs; writes calib.yml",
                     [](CLI::App& sub) -> Runner {
  struct Args {
    std::string left, right, board = "9x6", out = "calib.yml";
    double square = 0.03, max_pair_rms = 1.0, alpha = 0;
    int threads = 0;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("LEFT_GLOB", a->left, "Left images, a glob (quote it), e.g. 'cams/left*.jpg'")->required();
  sub.add_option("RIGHT_GLOB", a->right, "Right images, a glob; sorted names pair with the left ones")->required();
  sub.add_option("--board", a->board, "Chessboard inner corners COLSxROWS")->capture_default_str();
  sub.add_option("--square", a->square, "Chessboard square side (m); sets the unit of T")
      ->capture_default_str()->check(CLI::PositiveNumber);
  sub.add_option("--max-pair-rms", a->max_pair_rms, "Reject pairs reprojecting worse than this (px), then refit")
      ->capture_default_str()->check(CLI::PositiveNumber);
  sub.add_option("--alpha", a->alpha, "cv::stereoRectify free scaling (0 valid pixels only, 1 all, -1 default)")
      ->capture_default_str();
  sub.add_option("--out", a->out, "Output calib.yml (contract form: K1 D1 K2 D2 R T R1 R2 P1 P2 Q)")
      ->capture_default_str();
  AddThreadsOption(sub, a->threads);
  return [a]() {
    ThreadLimit limit(a->threads);
    StereoCalibrationOptions o;
    o.board = ParseBoard(a->board);
    o.square = a->square;
    o.max_pair_rms = a->max_pair_rms;
    if (!(a->alpha == -1 || (a->alpha >= 0 && a->alpha <= 1)))
      throw InputError("--alpha", std::to_string(a->alpha), "-1 or a value in [0, 1]");
    o.alpha = a->alpha;
    const auto left = GlobSorted(a->left, "LEFT_GLOB"), right = GlobSorted(a->right, "RIGHT_GLOB");
    const StereoCalibrationResult r = CalibrateStereo(left, right, o);
    WriteCalibYml(a->out, r.calib);
    for (const auto& p : r.pairs)
      if (!p.used) std::fprintf(stderr, "calibrate: rejected %s / %s: %s\n", p.left.c_str(), p.right.c_str(), p.reason.c_str());
    std::fprintf(stderr, "calibrate: RMS %.4f px over %d/%zu pairs; wrote %s\n", r.rms, r.pairs_used, r.pairs.size(),
                 a->out.c_str());
    std::printf("%s\n", r.ToJson().dump(2).c_str());
    return 0;
  };
});

}  // namespace
}  // namespace stepover::app
