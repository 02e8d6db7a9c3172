// stepover evaldisp DISP GT [--mask MASK] [--scale S]: scores a disparity map against
// ground truth with the Middlebury SDK's metrics and KITTI's D1
// (eval/disparity_metrics.h). Prints JSON on stdout (default) or, with --table, a
// one-screen table. Exit 0 when scored, 2 on bad input.
#include <cmath>
#include <cstdio>
#include <string>

#include "app/command.h"
#include "core/error.h"
#include "eval/disparity_metrics.h"

namespace stepover::app {
namespace {

CommandRegistrar reg("evaldisp", "Score a disparity map against ground truth (Middlebury SDK metrics, KITTI D1)",
                     [](CLI::App& sub) -> Runner {
  struct Args {
    std::string disp, gt, mask;
    double scale = 0, disp_scale = 0, max_disp = 0;
    int mask_threshold = 255;
    bool table = false;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("DISP", a->disp, "Estimated disparity: PFM (inf = hole) or integer PNG/PGM (0 = hole, --disp-scale)")
      ->required();
  sub.add_option("GT", a->gt,
                 "Ground truth: PFM (inf = unknown) or integer PNG/PGM (0 = unknown) scaled by --scale")
      ->required();
  sub.add_option("--mask", a->mask, "Evaluation mask, e.g. Middlebury mask0nocc.png (255 non-occluded, 128 occluded)");
  sub.add_option("--mask-threshold", a->mask_threshold, "Evaluate where mask >= this (255 non-occluded, 128 all)")
      ->capture_default_str()->check(CLI::Range(1, 255));
  sub.add_option("--scale", a->scale,
                 "GT integer scale (16 tsukuba, 8 Middlebury 2001, 4 2003, 3 2005/06 third size, 256 KITTI); "
                 "0 = infer from the path")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  sub.add_option("--disp-scale", a->disp_scale, "Scale of an integer DISP file (0 = as --scale / inferred)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  sub.add_option("--max-disp", a->max_disp, "Clip estimates to [0, max] as the SDK does with ndisp (0 = no clip)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  sub.add_flag("--table", a->table, "Print a text table instead of JSON");
  return [a]() {
    const cv::Mat gt = eval::LoadGroundTruthDisparity(a->gt, a->scale);
    const cv::Mat disp = eval::LoadGroundTruthDisparity(a->disp, a->disp_scale > 0 ? a->disp_scale : a->scale);
    cv::Mat mask;
    if (!a->mask.empty()) mask = eval::LoadEvalMask(a->mask);
    if (disp.size() != gt.size()) throw InputError(a->disp, "", "the size of " + a->gt);
    if (!mask.empty() && mask.size() != gt.size()) throw InputError(a->mask, "", "the size of " + a->gt);
    eval::EvalDispOptions o;
    o.mask_threshold = a->mask_threshold;
    o.max_disparity = a->max_disp;
    const eval::DisparityMetrics m = eval::EvaluateDisparity(disp, gt, mask, o);
    if (!a->table) {
      std::printf("%s\n", eval::ToJson(m).dump(2).c_str());
      return 0;
    }
    std::printf("evaluated %ld of %ld pixels, coverage %.2f %% (invalid %.2f %%)\n", m.evaluated, m.total_pixels,
                100.0 * m.coverage, m.invalid_pct);
    std::printf("%-8s %10s %10s\n", "bad >", "valid %", "all %");
    for (size_t i = 0; i < m.thresholds.size(); ++i)
      std::printf("%-8g %10.3f %10.3f\n", m.thresholds[i], m.bad_valid[i], m.bad_all[i]);
    std::printf("avgerr %.4f  rms %.4f  A50 %.3f  A90 %.3f  A95 %.3f  A99 %.3f (px, over covered)\n", m.avgerr, m.rms,
                m.a50, m.a90, m.a95, m.a99);
    std::printf("D1 valid %.3f %%  D1 all %.3f %%\n", m.d1_valid, m.d1_all);
    return 0;
  };
});

}  // namespace
}  // namespace stepover::app
