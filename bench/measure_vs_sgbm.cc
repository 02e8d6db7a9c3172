// Measure speed against one full-frame SGBM (issue 10, target 2): on one thread and the
// same pair in the same run, the time of `measure --method robust` and `--method paper`
// over the time of one full-frame OpenCV StereoSGBM MODE_SGBM_3WAY (128 disparities,
// block 5, P1 = 8 c 5^2, P2 = 32 c 5^2 on the 3-channel images), interleaved per
// repetition, medians of --reps (default 7). Beside them the other peer a user would pick,
// OpenCV contrib's QuasiDenseStereo (default parameters, full frame: eval/real_stereo.h's
// "opencv-qds"), in the same loop. Per-stage medians of both methods. Scenes:
// paper_box as rendered by `stepover dataset` (its own sensor noise and spp), 640x480 unless
// --size WxH. Not a test: prints Markdown (and writes it to --out FILE).
//   measure_vs_sgbm [--reps N] [--size WxH] [--scene NAME] [--out FILE]
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/stage_timer.h"
#include "core/stats.h"
#include "core/threads.h"
#include "eval/real_stereo.h"
#include "pipeline/paper/paper_method.h"
#include "pipeline/robust/robust_method.h"
#include "render/scene.h"
#include "render/stereo_pair.h"

using namespace stepover;
using namespace stepover::pipeline;

int main(int argc, char** argv) {
  stepover::ConfigureProcessAllocator();  // as the stepover program does
  int reps = 7, width = 640, height = 480;
  std::string out, scene_name = "paper_box";
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--reps") && i + 1 < argc) reps = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--out") && i + 1 < argc) out = argv[++i];
    else if (!std::strcmp(argv[i], "--scene") && i + 1 < argc) scene_name = argv[++i];
    else if (!std::strcmp(argv[i], "--size") && i + 1 < argc && std::sscanf(argv[i + 1], "%dx%d", &width, &height) == 2) ++i;
    else {
      std::fprintf(stderr, "usage: measure_vs_sgbm [--reps N] [--size WxH] [--scene NAME] [--out FILE]\n");
      return 2;
    }
  }
  if (width < 64 || height < 48) {
    std::fprintf(stderr, "measure_vs_sgbm: --size %dx%d: expected at least 64x48\n", width, height);
    return 2;
  }
  render::Scene scene = render::LoadScene(std::string(STEPOVER_SOURCE_DIR) + "/scenes/" + scene_name + ".json");
  // Another size keeps the 640 px field of view (square pixels), as bench/render_bench does.
  const double f = width / static_cast<double>(scene.camera.width);
  scene.camera.fx *= f, scene.camera.fy *= f;
  scene.camera.width = width, scene.camera.height = height;
  scene.camera.cx = (width - 1) / 2.0, scene.camera.cy = (height - 1) / 2.0;
  render::RenderOptions ro;
  ro.progress = false;
  const render::StereoPair pair = render::RenderStereoPair(scene, ro);
  const StereoInput in = MakeStereoInput(pair.left, pair.right, pair.calib, "(rendered in the benchmark)");

  ThreadLimit limit(1);
  cv::setNumThreads(1);
  const int cn = pair.left.channels();
  cv::Ptr<cv::StereoSGBM> sgbm =
      cv::StereoSGBM::create(0, 128, 5, 8 * cn * 25, 32 * cn * 25, 1, 0, 10, 100, 32, cv::StereoSGBM::MODE_SGBM_3WAY);
  std::vector<double> sgbm_ms, robust_ms, paper_ms, qds_ms;
  eval::StereoMatcherOptions qds_options;
  qds_options.method = "opencv-qds";
  qds_options.ndisp = 128;
  std::map<std::string, std::vector<double>> robust_stage, paper_stage;
  std::vector<std::string> robust_order, paper_order;
  Measurement mr, mp;
  for (int r = 0; r < reps; ++r) {
    {
      cv::Mat disp;
      StageTimer t;
      sgbm->compute(pair.left, pair.right, disp);
      sgbm_ms.push_back(t.ms());
    }
    {
      StageTimer t;
      eval::RunStereoMatcher(pair.left, pair.right, qds_options);
      qds_ms.push_back(t.ms());
    }
    {
      StageTimer t;
      mr = MeasureRobust(in, RobustOptions{});
      robust_ms.push_back(t.ms());
      for (const auto& s : mr.stages) {
        if (!robust_stage.count(s.name)) robust_order.push_back(s.name);
        robust_stage[s.name].push_back(s.ms);
      }
    }
    {
      StageTimer t;
      mp = MeasurePaper(in, PaperOptions{});
      paper_ms.push_back(t.ms());
      for (const auto& s : mp.stages) {
        if (!paper_stage.count(s.name)) paper_order.push_back(s.name);
        paper_stage[s.name].push_back(s.ms);
      }
    }
  }
  const double s = UpperMedian(sgbm_ms), rb = UpperMedian(robust_ms), pp = UpperMedian(paper_ms),
               q = UpperMedian(qds_ms);
  std::ostringstream md;
  char buf[512];
  md << "# Measure vs one full-frame SGBM\n\n"
     << "`build/bench/measure_vs_sgbm --reps " << reps << " --size " << width << "x" << height << " --scene "
     << scene_name << "`: one thread (TBB and OpenCV), the same rendered pair, the four interleaved per "
     << "repetition, medians of " << reps << ". SGBM: cv::StereoSGBM MODE_SGBM_3WAY, 128 disparities, block 5, "
     << "full frame, BGR. QuasiDenseStereo: OpenCV contrib's cv::stereo::QuasiDenseStereo, default parameters, "
     << "full frame, grey (eval/real_stereo.h `opencv-qds`, its dense matches read out), in the same loop. "
     << "Methods: MeasureRobust / MeasurePaper with default options (as `stepover measure`), "
     << "wall ms including every stage.\n\n"
     << ToMarkdown(CurrentEnvironment(1)) << "\n\n"
     << "| | ms (median) | / SGBM | / QuasiDenseStereo | target (issue 10) |\n|---|---:|---:|---:|---:|\n";
  std::snprintf(buf, sizeof buf, "| full-frame SGBM_3WAY | %.1f | 1.00 | %.2f | |\n", s, s / q);
  md << buf;
  std::snprintf(buf, sizeof buf, "| full-frame QuasiDenseStereo | %.1f | %.2f | 1.00 | |\n", q, q / s);
  md << buf;
  std::snprintf(buf, sizeof buf, "| robust | %.1f | %.2f | %.2f | <= 1.0 x SGBM |\n", rb, rb / s, rb / q);
  md << buf;
  std::snprintf(buf, sizeof buf, "| paper | %.1f | %.2f | %.2f | <= 0.5 x SGBM |\n\n", pp, pp / s, pp / q);
  md << buf;
  auto stages = [&](const char* title, const std::vector<std::string>& order,
                    std::map<std::string, std::vector<double>>& ms, const Measurement& m) {
    md << "## " << title << " per stage\n\n| stage | ms (median) |\n|---|---:|\n";
    for (const auto& name : order) {
      std::snprintf(buf, sizeof buf, "| %s | %.1f |\n", name.c_str(), UpperMedian(ms[name]));
      md << buf;
    }
    if (!m.obstacles.empty())
      std::snprintf(buf, sizeof buf, "\nResult: L %.4f W %.4f H %.4f m.\n\n", m.obstacles[0].length,
                    m.obstacles[0].width, m.obstacles[0].height);
    else
      std::snprintf(buf, sizeof buf, "\nResult: no obstacle (%s).\n\n", m.reason.c_str());
    md << buf;
  };
  stages("robust", robust_order, robust_stage, mr);
  stages("paper", paper_order, paper_stage, mp);
  std::printf("%s", md.str().c_str());
  if (!out.empty()) {
    WriteFileAtomic(out, md.str());
    std::printf("wrote %s\n", out.c_str());
  }
  return 0;
}
