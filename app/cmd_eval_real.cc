// stepover eval-real [--data DIR] [--out results/real]: the real-data report (issue 6).
// Runs the dense matchers on every Middlebury 2014 trainingQ, Middlebury 2003 and ETH3D
// two-view pair under DIR, scores them on non-occluded pixels (eval/disparity_metrics.h),
// calibrates OpenCV's stereo chessboard set against Bouguet's reference, and writes
// OUT/report.md and OUT/results.json.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>

#include <opencv2/core.hpp>

#include "app/command.h"
#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/error.h"
#include "core/threads.h"
#include "eval/real_data.h"

namespace stepover::app {
namespace {

CommandRegistrar reg("eval-real", "Score the dense matchers and the calibration on real data; writes report.md",
                     [](CLI::App& sub) -> Runner {
  struct Args {
    std::string data, out = "results/real", datasets = "all", methods = "grow,sgbm,opencv-sgbm,opencv-sgbm-wls,opencv-qds";
    bool no_calibration = false, quiet = false;
    int threads = 0;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("--data", a->data,
                 "Real data folder (default: $STEPOVER_REAL_DATA, else ../shared/data/real from the project root)");
  sub.add_option("--out", a->out, "Output folder: report.md, results.json")->capture_default_str();
  sub.add_option("--datasets", a->datasets, "Comma list of middlebury2014Q, middlebury2003, eth3d, middlebury2005_06, middlebury2001, or all")
      ->capture_default_str();
  sub.add_option("--methods", a->methods, "Comma list of grow, sgbm, opencv-sgbm, opencv-sgbm-wls, opencv-qds (report column order)")
      ->capture_default_str();
  sub.add_flag("--no-calibration", a->no_calibration, "Skip the chessboard calibration section");
  sub.add_flag("--quiet", a->quiet, "No progress on stderr");
  AddThreadsOption(sub, a->threads);
  return [a]() {
    ThreadLimit limit(a->threads);
    std::string data = a->data;
    if (data.empty()) {
      const char* env = std::getenv("STEPOVER_REAL_DATA");
      data = env && *env ? env : "../shared/data/real";
    }
    if (!std::filesystem::is_directory(data))
      throw InputError(data, "--data", "the real data folder (shared/data/real)");
    eval::RealEvalOptions o;
    o.methods.clear();
    std::stringstream ss(a->methods);
    for (std::string m; std::getline(ss, m, ',');)
      if (!m.empty()) o.methods.push_back(m);
    if (o.methods.empty()) throw InputError("--methods", a->methods, "at least one method");
    o.progress = !a->quiet;
    const auto pairs = eval::ListRealPairs(data, a->datasets);
    if (pairs.empty()) throw InputError(data, "--datasets", "at least one pair of " + a->datasets);
    const auto results = eval::EvaluateRealPairs(pairs, o);
    StereoCalibrationResult calib;
    const bool with_calib = !a->no_calibration;
    if (with_calib) calib = eval::CalibrateChessboardSet(data);
    const Environment env = CurrentEnvironment(CurrentThreadCount());
    MakeDirs(a->out);
    const std::string md = eval::RealReportMarkdown(results, o, with_calib ? &calib : nullptr, ToMarkdown(env));
    WriteFileAtomic((std::filesystem::path(a->out) / "report.md").string(), md);
    nlohmann::json j = eval::RealResultsToJson(results, with_calib ? &calib : nullptr);
    j["environment"] = ToJson(env);
    WriteFileAtomic((std::filesystem::path(a->out) / "results.json").string(), j.dump(2) + "\n");
    std::fprintf(stderr, "eval-real: %zu pairs x %zu methods; wrote %s/report.md\n", pairs.size(), o.methods.size(),
                 a->out.c_str());
    return 0;
  };
});

}  // namespace
}  // namespace stepover::app
