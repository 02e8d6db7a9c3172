// Per-stage milliseconds of the paper's method at 640x480 on one thread, and the paper's
// claim measured: SIFT extraction + matching restricted to the obstacle mask versus over
// the full frame, on the same pair in the same run. Not a test: prints Markdown (and
// writes it to --out FILE, e.g. results/bench_pipeline.md).
//   bench_pipeline [--reps N] [--out FILE]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/stage_timer.h"
#include "core/stats.h"
#include "core/threads.h"
#include "pipeline/paper/paper_method.h"
#include "render/scene.h"
#include "render/stereo_pair.h"

using namespace stepover;
using namespace stepover::pipeline;

int main(int argc, char** argv) {
  stepover::ConfigureProcessAllocator();  // as the stepover program does
  int reps = 7;
  std::string out;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--reps") && i + 1 < argc) reps = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--out") && i + 1 < argc) out = argv[++i];
  }
  // The pair: clean paper_box (sensor noise off, 64 spp, as in tests/pipeline), rendered on all cores.
  render::Scene scene = render::LoadScene(std::string(STEPOVER_SOURCE_DIR) + "/scenes/paper_box.json");
  scene.sensor.read_sigma = 0;
  scene.sensor.full_well = 0;
  scene.render.spp = 64;
  render::RenderOptions ro;
  ro.progress = false;
  const render::StereoPair pair = render::RenderStereoPair(scene, ro);
  StereoInput in;
  in.left = pair.left;
  in.right = pair.right;
  in.calib = pair.calib;

  // One thread from here on (TBB and OpenCV).
  ThreadLimit limit(1);
  cv::setNumThreads(1);
  const PaperOptions options;
  std::map<std::string, std::vector<double>> stage_ms;
  std::vector<double> total_ms, mask_sift, full_sift, nocrop_sift, full_grow;
  RegionGrowingResult full_dense;
  PaperDetails d;
  Measurement m;
  SparseMatchingResult masked, full, nocrop;
  for (int r = 0; r < reps; ++r) {
    m = MeasurePaper(in, options, &d);
    for (const auto& s : m.stages) stage_ms[s.name].push_back(s.ms);
    total_ms.push_back(m.total_ms);
    // SIFT + matching in the masks vs over the full frame (same options, same pair).
    SparseMatchingOptions so = options.sparse;
    {
      StageTimer t;
      masked = MatchSparse(in.left, in.right, d.seg_left.mask, d.seg_right.mask, so);
      mask_sift.push_back(t.ms());
    }
    {
      SparseMatchingOptions nc = so;
      nc.crop_to_mask = false;
      StageTimer t;
      nocrop = MatchSparse(in.left, in.right, d.seg_left.mask, d.seg_right.mask, nc);
      nocrop_sift.push_back(t.ms());
    }
    {
      StageTimer t;
      full = MatchSparse(in.left, in.right, cv::Mat(), cv::Mat(), so);
      full_sift.push_back(t.ms());
    }
    {
      // Region growing over the whole frame (as `stereo --method grow`), default options.
      std::vector<DenseSeed> seeds;
      for (const auto& s : full.inliers) seeds.push_back({s.left, s.disparity});
      full_dense = GrowRegions(in.left, in.right, cv::Mat(), seeds, RegionGrowingOptions{});
      full_grow.push_back(full_dense.ms);
    }
  }

  std::ostringstream md;
  md << "# Paper pipeline benchmark\n\n"
     << "`build/bench/bench_pipeline --reps " << reps << "`: the paper's method (`stepover measure --method paper`) on "
     << "clean `paper_box` (scenes/paper_box.json with sensor noise off and 64 spp, as in the tests), 640x480, **one thread** "
     << "(TBB and OpenCV), median of " << reps << " runs.\n\n"
     << ToMarkdown(CurrentEnvironment(1)) << "\n\n"
     << "## Per-stage milliseconds\n\n| stage | ms (median) | figures |\n|---|---:|---|\n";
  const char* order[] = {"segmentation", "sparse_matching", "region_growing", "height", "triangulation", "extents",
                         "decision"};
  for (const char* name : order) {
    const StageReport* s = m.Stage(name);
    if (!s) continue;
    std::string fig;
    for (const char* k : {"mask_area", "keypoints", "matches", "inliers", "dense_points", "coverage", "points",
                          "top_edge_points", "height", "LX", "LY", "LZ"})
      if (s->figures.contains(k)) {
        std::ostringstream f;
        f << k << " " << s->figures[k].dump();
        fig += (fig.empty() ? "" : ", ") + f.str();
      }
    char line[512];
    std::snprintf(line, sizeof line, "| %s | %.2f | %s |\n", name, UpperMedian(stage_ms[name]), fig.c_str());
    md << line;
  }
  char buf[1024];
  std::snprintf(buf, sizeof buf, "| **total** | **%.2f** | |\n\n", UpperMedian(total_ms));
  md << buf;
  if (!m.obstacles.empty()) {
    const auto& b = pair.truth.at("boxes").at(0);
    std::snprintf(buf, sizeof buf,
                  "Result: length %.4f m (truth %.4f), width %.4f m (truth %.4f), height %.4f m (truth %.4f).\n\n",
                  m.obstacles[0].length, b.at("length").get<double>(), m.obstacles[0].width,
                  b.at("width").get<double>(), m.obstacles[0].height, b.at("height").get<double>());
    md << buf;
  }
  const double mm = UpperMedian(mask_sift), fm = UpperMedian(full_sift);
  md << "## SIFT extraction + matching: obstacle mask vs full frame (same pair, same run)\n\n"
     << "| region | keypoints (L + R) | matches | final inliers | ms (median) |\n|---|---:|---:|---:|---:|\n";
  std::snprintf(buf, sizeof buf, "| mask (left %d px, right %d px) | %zu | %zu | %zu | %.2f |\n",
                cv::countNonZero(d.seg_left.mask), cv::countNonZero(d.seg_right.mask),
                masked.keypoints_left.size() + masked.keypoints_right.size(), masked.putative.size(),
                masked.inliers.size(), mm);
  md << buf;
  std::snprintf(buf, sizeof buf, "| mask, SIFT on the whole image (crop_to_mask off) | %zu | %zu | %zu | %.2f |\n",
                nocrop.keypoints_left.size() + nocrop.keypoints_right.size(), nocrop.putative.size(),
                nocrop.inliers.size(), UpperMedian(nocrop_sift));
  md << buf;
  std::snprintf(buf, sizeof buf, "| full frame (640x480) | %zu | %zu | %zu | %.2f |\n\n",
                full.keypoints_left.size() + full.keypoints_right.size(), full.putative.size(), full.inliers.size(),
                fm);
  md << buf;
  std::snprintf(buf, sizeof buf,
                "Full frame / mask time ratio: **%.2fx** (area ratio %.1fx). OpenCV's SIFT builds its scale "
                "pyramid over the whole image it is given and applies the mask to the keypoints afterwards, so "
                "passing the mask alone saves only descriptors and matching (full / mask-without-crop: %.2fx); "
                "running SIFT on the mask's bounding box (+%d px) is what makes the paper's saving real.\n",
                fm / std::max(mm, 1e-9), 640.0 * 480.0 / std::max(1, cv::countNonZero(d.seg_left.mask)),
                fm / std::max(UpperMedian(nocrop_sift), 1e-9), options.sparse.crop_margin);
  md << buf;
  {
    double sum = 0;
    int n = 0, bad2 = 0;
    for (int y = 0; y < pair.disp0.rows; ++y)
      for (int x = 0; x < pair.disp0.cols; ++x) {
        const float e = full_dense.disparity.at<float>(y, x), g = pair.disp0.at<float>(y, x);
        if (!std::isfinite(e) || !std::isfinite(g)) continue;
        sum += std::abs(e - g), bad2 += std::abs(e - g) > 2.0, ++n;
      }
    std::snprintf(buf, sizeof buf,
                  "\n## Region growing over the full frame (640x480, default RegionGrowingOptions, %zu SIFT seeds)\n\n"
                  "%.2f ms (median), %d px matched (%.1f %% of the frame), MAE %.3f px, bad-2 %.2f %% against "
                  "disp0 (the floor's tile interiors are textureless: they stay unmatched).\n",
                  full.inliers.size(), UpperMedian(full_grow), n, 100.0 * n / (640.0 * 480.0), n ? sum / n : 0.0,
                  n ? 100.0 * bad2 / n : 0.0);
    md << buf;
  }
  std::printf("%s", md.str().c_str());
  if (!out.empty()) WriteFileAtomic(out, md.str());
  return 0;
}
