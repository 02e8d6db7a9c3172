// The robust method against the paper's on the same rendered scenes (issue 4's closing
// note): per axis the error in mm and %, and per method the milliseconds per pair at
// 640x480 on one thread. Writes a Markdown table (results/robust_vs_paper.md by default).
//   robust_vs_paper [--out FILE] [--scenes a,b,...] [--spp N] [--methods paper,robust]
//                   [-v] [--debug DIR] [--set KEY=VALUE ...]
// -v prints per-scene diagnostics (disparity vs ground truth, HSI mask vs truth, floor
// and box figures); --debug writes each pair and the robust method's debug files;
// --set overrides a robust option (see the list below) for experiments.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/threads.h"
#include "pipeline/paper/paper_method.h"
#include "pipeline/robust/geometry_method.h"
#include "pipeline/robust/robust_debug.h"
#include "pipeline/robust/robust_method.h"
#include "pipeline/stereo/zncc.h"
#include "pipeline/stereo_input.h"
#include "render/scene.h"
#include "render/stereo_pair.h"

using namespace stepover;

namespace {

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string x;
  while (std::getline(ss, x, ',')) out.push_back(x);
  return out;
}

struct Row {
  std::string scene, condition, method;
  bool found = false;
  double err[3] = {0, 0, 0}, pct[3] = {0, 0, 0}, sigma[3] = {0, 0, 0};
  double ms = 0;
  std::string reason;
};

}  // namespace

int main(int argc, char** argv) {
  stepover::ConfigureProcessAllocator();  // as the stepover program does
  std::string out = std::string(STEPOVER_SOURCE_DIR) + "/results/robust_vs_paper.md";
  std::vector<std::string> scenes = {"paper_box",        "tiles_red_box",   "wood_blue_box_yawed", "small_box_near",
                                     "large_box_far",    "low_sun_shadow",  "dim_light",           "overexposed",
                                     "textureless_box",  "carpet_grey_on_grey"};
  std::vector<std::string> methods = {"paper", "robust"};
  int spp = 4;
  bool verbose = false;
  std::string debug;
  std::vector<std::pair<std::string, double>> sets;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) out = argv[++i];
    else if (a == "--scenes" && i + 1 < argc) scenes = Split(argv[++i]);
    else if (a == "--methods" && i + 1 < argc) methods = Split(argv[++i]);
    else if (a == "--spp" && i + 1 < argc) spp = std::atoi(argv[++i]);
    else if (a == "-v") verbose = true;
    else if (a == "--debug" && i + 1 < argc) debug = argv[++i];
    else if (a == "--set" && i + 1 < argc) {
      const std::string kv = argv[++i];
      sets.emplace_back(kv.substr(0, kv.find('=')), std::atof(kv.substr(kv.find('=') + 1).c_str()));
    }
    else {
      std::fprintf(stderr, "usage: robust_vs_paper [--out FILE] [--scenes a,b] [--methods paper,robust] [--spp N] [-v] [--debug DIR]\n");
      return 2;
    }
  }
  ThreadLimit one(1);
  cv::setNumThreads(1);
  std::vector<Row> rows;
  for (const auto& name : scenes) {
    for (int noisy = 0; noisy < 2; ++noisy) {
      render::Scene s = render::LoadScene(std::string(STEPOVER_SOURCE_DIR) + "/scenes/" + name + ".json");
      s.render.spp = spp;
      if (noisy) {
        s.sensor.read_sigma = 4.0;
        s.sensor.jpeg_quality = 80;
      }
      render::RenderOptions ro;
      ro.progress = false;
      const render::StereoPair pair = render::RenderStereoPair(s, ro);
      const pipeline::StereoInput in = pipeline::MakeStereoInput(pair.left, pair.right, pair.calib, name);
      const auto& tb = pair.truth.at("boxes").at(0);
      const double truth[3] = {tb.at("length").get<double>(), tb.at("width").get<double>(),
                               tb.at("height").get<double>()};
      for (const auto& method : methods) {
        pipeline::Measurement m;
        if (method == "paper") {
          pipeline::PaperOptions po;
          po.robot = s.robot;
          m = pipeline::MeasurePaper(in, po);
        } else if (method == "geometry") {
          pipeline::GeometryOptions go;
          go.robot = s.robot;
          for (const auto& [k, v] : sets) {
            if (k == "gtdisp") go.precomputed_disparity = pair.disp0.clone();
            else if (k == "uniq") go.sgbm.uniqueness_ratio = int(v);
            else if (k == "speckle") go.sgbm.speckle_window = int(v);
            else if (k == "rr") go.sgbm.refine_radius = int(v);
            else if (k == "mode") go.sgbm.mode = v == 0 ? "sgbm" : v == 1 ? "hh" : "3way";
            else if (k == "block") go.sgbm.block_size = int(v);
            else if (k == "edges") go.box.edge_search_px = v != 0 ? go.box.edge_search_px : std::vector<double>{};
          }
          m = pipeline::MeasureGeometry(in, go);
        } else {
          pipeline::RobustOptions ro2;
          ro2.robot = s.robot;
          for (const auto& [k, v] : sets) {
            if (k == "block") ro2.sgbm.block_size = int(v);
            else if (k == "texture") ro2.sgbm.min_texture = v;
            else if (k == "uniq") ro2.sgbm.uniqueness_ratio = int(v);
            else if (k == "mode") ro2.sgbm.mode = v == 0 ? "sgbm" : v == 1 ? "hh" : "3way";
            else if (k == "erode") ro2.sgbm.edge_erode = int(v);
            else if (k == "p1") ro2.sgbm.p1_factor = int(v);
            else if (k == "p2") ro2.sgbm.p2_factor = int(v);
            else if (k == "cap") ro2.sgbm.pre_filter_cap = int(v);
            else if (k == "seg") ro2.use_segmentation = v != 0;
            else if (k == "freespace") ro2.box.free_space = v != 0;
            else if (k == "loss") ro2.box.loss_scale = v;
            else if (k == "voxel") ro2.cloud.voxel_size = v;
            else if (k == "minh") ro2.cluster.min_height = v;
            else if (k == "rg") ro2.matcher = v != 0 ? "region_growing" : "sgbm";
            else if (k == "refine") ro2.refine_triangulation = v != 0;
            else if (k == "speckle") ro2.sgbm.speckle_window = int(v);
            else if (k == "gtdisp") ro2.precomputed_disparity = pair.disp0.clone();
            else if (k == "sil") ro2.silhouette = v != 0;
            else if (k == "silw") ro2.box.silhouette_weight = v;
            else if (k == "silr") ro2.silhouette_right = v != 0;
            else if (k == "exw") ro2.box.edge_excess_weight = v;
            else if (k == "iters") ro2.box.max_iterations = int(v);
            else if (k == "rr") ro2.sgbm.refine_radius = int(v);
            else if (k == "zncc") ro2.sgbm.refine_min_zncc = v;
            else if (k == "rstd") ro2.sgbm.refine_min_std = v;
            else if (k == "ring") ro2.ring_inner_px = int(v);
            else if (k == "dil") ro2.mask_dilate_px = int(v);
            else { std::fprintf(stderr, "unknown --set %s\n", k.c_str()); return 2; }
          }
          pipeline::RobustDetails det;
          m = pipeline::MeasureRobust(in, ro2, &det);
          if (verbose) {
            // Disparity against the ground truth, on the box and on the floor.
            for (int id : {1, 0}) {
              double sum = 0, sabs = 0;
              int n = 0, bad = 0, gt_n = 0;
              for (int y = 0; y < pair.disp0.rows; ++y)
                for (int x = 0; x < pair.disp0.cols; ++x) {
                  if (pair.mask_left.at<uint16_t>(y, x) != id || !det.roi.contains({x, y})) continue;
                  const float g = pair.disp0.at<float>(y, x), e = m.disparity.at<float>(y, x);
                  if (!std::isfinite(g)) continue;
                  ++gt_n;
                  if (!std::isfinite(e)) continue;
                  ++n;
                  sum += e - g;
                  sabs += std::abs(e - g);
                  bad += std::abs(e - g) > 1 ? 1 : 0;
                }
              std::fprintf(stderr, "  disparity %s: %d/%d px, bias %+.3f, mae %.3f, bad1 %.2f%%\n", id ? "box" : "floor",
                           n, gt_n, n ? sum / n : 0, n ? sabs / n : 0, n ? 100.0 * bad / n : 0);
            }
            {
              // Which disparity do the images themselves prefer: the truth's or ours?
              cv::Mat gl, gr;
              cv::cvtColor(in.left, gl, cv::COLOR_BGR2GRAY);
              cv::cvtColor(in.right, gr, cv::COLOR_BGR2GRAY);
              gl.convertTo(gl, CV_32F);
              gr.convertTo(gr, CV_32F);
              auto zncc = [&](int x, int y, double d) {
                const int r = 4;
                pipeline::ZnccSums s;
                for (int dy = -r; dy <= r; ++dy)
                  for (int dx = -r; dx <= r; ++dx) {
                    const double xs = x + dx - d;
                    const int x0 = int(std::floor(xs));
                    const double t = xs - x0;
                    s.Add(gl.at<float>(y + dy, x + dx),
                          (1 - t) * gr.at<float>(y + dy, x0) + t * gr.at<float>(y + dy, x0 + 1));
                  }
                return pipeline::Zncc(s, (2 * r + 1) * (2 * r + 1), 0.0);
              };
              for (double sy : {-1.0, -0.5, 0.0, 0.5, 1.0})
                for (double sx : {-0.5, 0.0, 0.5}) {
                  double sum = 0;
                  int cnt = 0;
                  for (int y = 20; y < gl.rows - 20; ++y)
                    for (int x = 150; x < gl.cols - 20; ++x) {
                      const float g = pair.disp0.at<float>(y, x);
                      if (!std::isfinite(g) || pair.occlusion_left.at<uchar>(y, x)) continue;
                      cv::Mat patch;
                      const double xs = x - g + sx, ys = y + sy;
                      const int x0 = int(std::floor(xs)), y0 = int(std::floor(ys));
                      const double tx = xs - x0, ty = ys - y0;
                      const double v = (1 - ty) * ((1 - tx) * gr.at<float>(y0, x0) + tx * gr.at<float>(y0, x0 + 1)) +
                                       ty * ((1 - tx) * gr.at<float>(y0 + 1, x0) + tx * gr.at<float>(y0 + 1, x0 + 1));
                      sum += std::abs(v - gl.at<float>(y, x));
                      ++cnt;
                    }
                  std::fprintf(stderr, "  warp right->left with GT, shift (%+.1f, %+.1f): mean |diff| %.3f DN\n", sx, sy, sum / cnt);
                }
              int n = 0, gt_better = 0, est_better = 0;
              double zg = 0, ze = 0;
              for (int y = 10; y < gl.rows - 10; y += 2)
                for (int x = 150; x < gl.cols - 10; x += 2) {
                  if (pair.mask_left.at<uint16_t>(y, x) != 1) continue;
                  const float g = pair.disp0.at<float>(y, x), e = m.disparity.at<float>(y, x);
                  if (!std::isfinite(g) || !std::isfinite(e) || std::abs(e - g) < 0.5) continue;
                  const double a = zncc(x, y, g), b = zncc(x, y, e);
                  ++n, zg += a, ze += b;
                  (a > b ? gt_better : est_better)++;
                }
              std::fprintf(stderr, "  box px off by >0.5: %d, zncc(gt) %.3f zncc(est) %.3f; gt better %d, est better %d\n", n,
                           n ? zg / n : 0, n ? ze / n : 0, gt_better, est_better);
            }
            if (det.segmentation.found) {
              int fp = 0, fn = 0, tp = 0;
              for (int y = 0; y < pair.mask_left.rows; ++y)
                for (int x = 0; x < pair.mask_left.cols; ++x) {
                  const bool t = pair.mask_left.at<uint16_t>(y, x) == 1, e = det.segmentation.mask.at<uchar>(y, x) != 0;
                  fp += e && !t, fn += t && !e, tp += t && e;
                }
              std::fprintf(stderr, "  hsi mask: tp %d fp %d fn %d IoU %.3f\n", tp, fp, fn, double(tp) / (tp + fp + fn));
              cv::Mat vis = in.left.clone();
              for (int y = 0; y < vis.rows; ++y)
                for (int x = 0; x < vis.cols; ++x) {
                  const bool t = pair.mask_left.at<uint16_t>(y, x) == 1, e = det.segmentation.mask.at<uchar>(y, x) != 0;
                  if (e && !t) vis.at<cv::Vec3b>(y, x) = {255, 255, 0};
                  if (t && !e) vis.at<cv::Vec3b>(y, x) = {255, 0, 255};
                }
              if (!debug.empty()) {
                MakeDirs(debug);
                cv::imwrite(debug + "/" + name + (noisy ? "_noisy" : "_clean") + "_mask_vs_truth.png", vis);
              }
            }
            cv::Mat err(pair.disp0.size(), CV_8UC3, cv::Scalar(0, 0, 0));
            for (int y = 0; y < err.rows; ++y)
              for (int x = 0; x < err.cols; ++x) {
                const float g = pair.disp0.at<float>(y, x), e = m.disparity.at<float>(y, x);
                if (!std::isfinite(g) || !std::isfinite(e)) continue;
                const float de = e - g;  // blue: too small, red: too large, 2 px = full
                const uchar a = cv::saturate_cast<uchar>(std::abs(de) * 127.5);
                err.at<cv::Vec3b>(y, x) = de > 0 ? cv::Vec3b(40, 40, std::max<uchar>(a, 40)) : cv::Vec3b(std::max<uchar>(a, 40), 40, 40);
              }
            if (!debug.empty()) {
              MakeDirs(debug);
              cv::imwrite(debug + "/" + name + (noisy ? "_noisy" : "_clean") + "_disparity_error.png", err);
            }
            std::fprintf(stderr, "  truth box: %s\n  floor: %s\n", tb.dump().c_str(), m.Stage("floor_fit")->figures.dump().c_str());
            if (m.Stage("box_fit")) std::fprintf(stderr, "  box: %s\n", m.Stage("box_fit")->figures.dump().c_str());
            if (m.Stage("refine_triangulation"))
              std::fprintf(stderr, "  refine_triangulation: %s (%.1f ms)\n",
                           m.Stage("refine_triangulation")->figures.dump().c_str(), m.Stage("refine_triangulation")->ms);
          }
          if (!debug.empty()) {
            const std::string dd = debug + "/" + name + (noisy ? "_noisy" : "_clean");
            render::WriteStereoPair(dd, pair);
            pipeline::WriteRobustDebug(dd, in, m, det);
          }
        }
        Row r;
        r.scene = name;
        r.condition = noisy ? "noisy" : "clean";
        r.method = method;
        r.ms = m.total_ms;
        r.found = !m.obstacles.empty();
        r.reason = m.reason;
        if (r.found) {
          const auto& o = m.obstacles[0];
          const double v[3] = {o.length, o.width, o.height};
          const std::optional<double> sg[3] = {o.sigma_length, o.sigma_width, o.sigma_height};
          for (int k = 0; k < 3; ++k) {
            r.err[k] = 1000 * (v[k] - truth[k]);
            r.pct[k] = 100 * (v[k] - truth[k]) / truth[k];
            r.sigma[k] = sg[k] ? 1000 * *sg[k] : 0;
          }
        }
        if (!m.obstacles.empty() && m.Stage("cluster")) {
          std::fprintf(stderr, "  cluster %s\n", m.Stage("cluster")->figures.dump().c_str());
          if (verbose) {
            for (const auto& c : m.obstacles[0].footprint_floor) std::fprintf(stderr, "   fit (%.4f %.4f)", c.x(), c.y());
            std::fprintf(stderr, "\n");
            for (int k = 0; k < 4; ++k) std::fprintf(stderr, "   gt  (%.4f %.4f)", tb["corners_world"][k][0].get<double>(), tb["corners_world"][k][1].get<double>());
            std::fprintf(stderr, "\n");
          }
        }
        std::fprintf(stderr, "%-22s %-5s %-6s %s L %+7.2f W %+7.2f H %+7.2f mm (sigma %.2f %.2f %.2f)  %.0f ms %s\n",
                     name.c_str(), r.condition.c_str(), method.c_str(), r.found ? "ok  " : "NONE", r.err[0], r.err[1],
                     r.err[2], r.sigma[0], r.sigma[1], r.sigma[2], r.ms, r.reason.c_str());
        rows.push_back(r);
      }
    }
  }

  // The table, then per method and condition the mean |error| and the mean time.
  std::ostringstream md;
  md << "# Robust vs paper method on ten rendered scenes\n\n"
     << "Generated by `bench/robust_vs_paper` (build target `robust_vs_paper`). Each scene of `scenes/` rendered at "
        "640x480 with spp "
     << spp
     << ", once as the file says (\"clean\") and once with read noise 4 DN and JPEG quality 80 (\"noisy\"). "
        "Error = measured - truth (length >= width on both sides). Time = `Measurement::total_ms`, one thread "
        "(TBB and OpenCV limited to 1).\n\n"
     << ToMarkdown(CurrentEnvironment(1)) << "\n"
     << "| scene | condition | method | L err mm (%) | W err mm (%) | H err mm (%) | 1-sigma L/W/H mm | ms |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    md << "| " << r.scene << " | " << r.condition << " | " << r.method << " | ";
    if (!r.found) {
      md << "not found: " << r.reason << " | | | | " << cv::format("%.0f", r.ms) << " |\n";
      continue;
    }
    for (int k = 0; k < 3; ++k) md << cv::format("%+.2f (%+.1f%%) | ", r.err[k], r.pct[k]);
    md << (r.sigma[0] > 0 ? cv::format("%.2f / %.2f / %.2f", r.sigma[0], r.sigma[1], r.sigma[2]) : std::string("-"))
       << " | " << cv::format("%.0f", r.ms) << " |\n";
  }
  md << "\n## Summary (mean |error| over the scenes where the method found the box)\n\n"
     << "| method | condition | found | mean abs L mm (%) | mean abs W mm (%) | mean abs H mm (%) | max abs mm | mean ms/pair |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  for (const auto& method : methods)
    for (const char* cond : {"clean", "noisy"}) {
      int n = 0, total = 0;
      double a[3] = {0, 0, 0}, p[3] = {0, 0, 0}, mx = 0, ms = 0;
      for (const auto& r : rows) {
        if (r.method != method || r.condition != cond) continue;
        ++total;
        ms += r.ms;
        if (!r.found) continue;
        ++n;
        for (int k = 0; k < 3; ++k) {
          a[k] += std::abs(r.err[k]);
          p[k] += std::abs(r.pct[k]);
          mx = std::max(mx, std::abs(r.err[k]));
        }
      }
      md << "| " << method << " | " << cond << " | " << n << "/" << total << " | ";
      for (int k = 0; k < 3; ++k) md << (n ? cv::format("%.2f (%.1f%%)", a[k] / n, p[k] / n) : std::string("-")) << " | ";
      md << (n ? cv::format("%.2f", mx) : std::string("-")) << " | " << (total ? cv::format("%.0f", ms / total) : "-")
         << " |\n";
    }
  MakeDirs(out.substr(0, out.find_last_of('/')));
  WriteFileAtomic(out, md.str());
  std::printf("%s", md.str().c_str());
  return 0;
}
