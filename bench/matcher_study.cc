// The robust method's dense matcher, studied on a rendered dataset (issue 12.3): for each
// variant of the SGBM settings, the disparity's coverage and error in the box and on the
// floor around it, against the ground truth, per condition (floor type, box texture).
// Parameters are chosen on the tune half of a split sweep and reported on the test half.
//   matcher_study --dataset DIR --sweep SWEEP.json [--split tune|test] [--first N]
//                 [--variants a,b,...] [--by factor,...] [--threads N]
// Prints a Markdown table per grouping factor, then where the fattening lies (by distance
// from the box, and on which side).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <mutex>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

#include <oneapi/tbb/parallel_for.h>
#include <opencv2/imgproc.hpp>

#include "core/environment.h"
#include "core/stats.h"
#include "core/threads.h"
#include "eval/dataset.h"
#include "eval/evaluate.h"
#include "eval/metrics.h"
#include "eval/sweep.h"
#include "pipeline/stereo/sgbm_disparity.h"
#include "pipeline/stereo_input.h"

using namespace stepover;

namespace {

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string x;
  while (std::getline(ss, x, ','))
    if (!x.empty()) out.push_back(x);
  return out;
}

struct Variant {
  std::string name;
  pipeline::SgbmOptions o;
  double scale = 1.0;  // match at this fraction of the resolution
  bool upside_down = false;  // match the pair turned upside down (and turn the disparity back)
};

std::vector<Variant> Variants() {
  std::vector<Variant> v;
  auto add = [&](const std::string& name, auto&& f, double scale = 1.0, bool upside_down = false) {
    Variant x;
    x.name = name;
    f(x.o);
    x.scale = scale;
    x.upside_down = upside_down;
    v.push_back(x);
  };
  add("current", [](pipeline::SgbmOptions&) {});
  add("norefine", [](pipeline::SgbmOptions& o) { o.refine_radius = 0; });
  // MODE_SGBM's one pass aggregates from above only: on a floor, whose disparity grows down
  // the image, that biases it (the "floor bias" column); upside down, the other way.
  add("norefine_upside_down", [](pipeline::SgbmOptions& o) { o.refine_radius = 0; }, 1.0, true);
  add("norefine_hh", [](pipeline::SgbmOptions& o) {
    o.refine_radius = 0;
    o.mode = "hh";
  });
  add("norefine_3way", [](pipeline::SgbmOptions& o) {
    o.refine_radius = 0;
    o.mode = "3way";
  });
  add("fill", [](pipeline::SgbmOptions& o) {
    o.refine_radius = 0;
    o.uniqueness_ratio = 0;
    o.speckle_window = 0;
  });
  add("fill_hh", [](pipeline::SgbmOptions& o) {
    o.refine_radius = 0;
    o.uniqueness_ratio = 0;
    o.speckle_window = 0;
    o.mode = "hh";
  });
  add("fill_b7", [](pipeline::SgbmOptions& o) {
    o.refine_radius = 0;
    o.uniqueness_ratio = 0;
    o.speckle_window = 0;
    o.block_size = 7;
  });
  add("fill_p2x", [](pipeline::SgbmOptions& o) {
    o.refine_radius = 0;
    o.uniqueness_ratio = 0;
    o.speckle_window = 0;
    o.p2_factor = 96;
  });
  add("u5", [](pipeline::SgbmOptions& o) {
    o.refine_radius = 0;
    o.uniqueness_ratio = 5;
  });
  add("u5_lr2", [](pipeline::SgbmOptions& o) {
    o.refine_radius = 0;
    o.uniqueness_ratio = 5;
    o.lr_tolerance = 2.0;
  });
  add("3way_fill", [](pipeline::SgbmOptions& o) {
    o.refine_radius = 0;
    o.uniqueness_ratio = 0;
    o.speckle_window = 0;
    o.mode = "3way";
  });
  add("half_fill", [](pipeline::SgbmOptions& o) {
    o.refine_radius = 0;
    o.uniqueness_ratio = 0;
    o.speckle_window = 0;
  }, 0.5);
  return v;
}

struct Acc {
  double n = 0, box_cov = 0, box_epe = 0, box_bad1 = 0, floor_cov = 0, floor_epe = 0, floor_bad1 = 0, ms = 0;
  double box_n = 0, floor_n = 0;
  std::vector<float> floor_bias;  // each pair's
  double ring_n = 0, ring_fat = 0, ring_far = 0;
};

// The floor within 8 px of the box, by Chebyshev distance from the box (1 = next to it):
// matched pixels and, of them, those matched more than 1 px too near (fattened), and the
// ones more than 1 px too far; of the fattened ones, how many lie beside the box along their row,
// how many of those the right camera cannot see (the left image's occlusion mask), and
// their errors (px).
struct Fattening {
  static constexpr int kMaxDist = 8;
  double matched[kMaxDist + 1] = {}, fat[kMaxDist + 1] = {};
  double farther = 0;  // matched more than 1 px farther than the truth, any distance
  double lateral = 0, lateral_occluded = 0;
  std::vector<float> lateral_err;
  double Matched() const { return std::accumulate(matched, matched + kMaxDist + 1, 0.0); }
  double Fattened() const { return std::accumulate(fat, fat + kMaxDist + 1, 0.0); }
  void Add(const Fattening& o) {
    for (int k = 0; k <= kMaxDist; ++k) matched[k] += o.matched[k], fat[k] += o.fat[k];
    farther += o.farther, lateral += o.lateral, lateral_occluded += o.lateral_occluded;
    lateral_err.insert(lateral_err.end(), o.lateral_err.begin(), o.lateral_err.end());
  }
};

struct Region {
  double px = 0, covered = 0, abs = 0, bad1 = 0;
  std::vector<float> signed_err;  // matched minus true (px)
};

}  // namespace

int main(int argc, char** argv) {
  stepover::ConfigureProcessAllocator();  // as the stepover program does
  std::string dataset, sweep_path, split, only, by = "floor,box_texture";
  int first = 0, threads = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--dataset") dataset = next();
    else if (a == "--sweep") sweep_path = next();
    else if (a == "--split") split = next();
    else if (a == "--first") first = std::atoi(next().c_str());
    else if (a == "--variants") only = next();
    else if (a == "--by") by = next();
    else if (a == "--threads") threads = std::atoi(next().c_str());
    else {
      std::fprintf(stderr, "usage: matcher_study --dataset DIR --sweep SWEEP [--split tune|test] [--first N] "
                           "[--variants a,b] [--by factors] [--threads N]\n");
      return 2;
    }
  }
  if (dataset.empty() || sweep_path.empty()) {
    std::fprintf(stderr, "matcher_study: --dataset and --sweep are required\n");
    return 2;
  }
  ThreadLimit limit(threads);
  const eval::Sweep sweep = eval::LoadSweep(sweep_path);
  std::vector<eval::SweepItem> items;
  for (int i = 0; i < sweep.NumScenes(); ++i) {
    eval::SweepItem it = eval::ExpandItem(sweep, i);
    if (!split.empty() && eval::SplitOf(it.seed, sweep.tune_fraction) != split) continue;
    items.push_back(std::move(it));
    if (first > 0 && static_cast<int>(items.size()) >= first) break;
  }
  std::vector<Variant> variants;
  for (const Variant& v : Variants())
    if (only.empty() || only.find(v.name) != std::string::npos) variants.push_back(v);
  const std::vector<std::string> groups = Split(by);
  // results[variant][group "factor=level"] -> accumulators
  std::vector<std::map<std::string, Acc>> acc(variants.size());
  std::vector<Fattening> fattening(variants.size());
  std::mutex mu;
  tbb::parallel_for(0, static_cast<int>(items.size()), 1, [&](int k) {
    const eval::SweepItem& item = items[k];
    render::StereoPair pair;
    try {
      pair = eval::LoadPairFolder(dataset + "/" + item.name);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "skip %s: %s\n", item.name.c_str(), e.what());
      return;
    }
    const int box = eval::NearestTrueBox(pair.truth);
    const cv::Mat gt_box = pair.mask_left == (box + 1);
    const cv::Rect bb = cv::boundingRect(gt_box);
    cv::Rect near(bb.x - bb.width * 3 / 4, bb.y - bb.height * 3 / 4, bb.width * 5 / 2, bb.height * 5 / 2);
    near &= cv::Rect(0, 0, gt_box.cols, gt_box.rows);
    cv::Mat gt_floor = cv::Mat::zeros(gt_box.size(), CV_8U);
    gt_floor(near).setTo(255);
    gt_floor &= (pair.mask_left == 0);
    // Chebyshev distance (px) from the box: its floor within 8 px is where SGBM's
    // foreground fattening lands.
    cv::Mat dist_box;
    cv::distanceTransform(gt_box == 0, dist_box, cv::DIST_C, 3);
    // Beside the box: the box within kMaxDist px along the row.
    cv::Mat beside_box;
    cv::dilate(gt_box, beside_box, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * Fattening::kMaxDist + 1, 1)));
    const cv::Mat left = pipeline::ToBgr8(pair.left), right = pipeline::ToBgr8(pair.right);
    std::vector<std::string> keys = {"all"};
    for (const auto& g : groups)
      for (const auto& [f, v] : item.factors)
        if (f == g) keys.push_back(g + "=" + eval::LevelLabelOf(v));
    // The search range: the scene's (Middlebury ndisp); the matcher's quality is studied here,
    // not how a method bounds its range.
    const int ndisp = std::max(64, pair.truth.value("ndisp", 128));
    for (size_t vi = 0; vi < variants.size(); ++vi) {
      Variant var = variants[vi];
      var.o.num_disparities = ndisp;
      cv::Mat disp;
      double ms = 0;
      if (var.upside_down) {
        cv::Mat lf, rf;
        cv::flip(left, lf, 0);
        cv::flip(right, rf, 0);
        const pipeline::SgbmResult r = pipeline::ComputeSgbmDisparity(lf, rf, cv::Mat(), var.o);
        cv::flip(r.disparity, disp, 0);
        ms = r.ms;
      } else if (var.scale == 1.0) {
        const pipeline::SgbmResult r = pipeline::ComputeSgbmDisparity(left, right, cv::Mat(), var.o);
        disp = r.disparity;
        ms = r.ms;
      } else {
        cv::Mat l2, r2;
        cv::resize(left, l2, cv::Size(), var.scale, var.scale, cv::INTER_AREA);
        cv::resize(right, r2, cv::Size(), var.scale, var.scale, cv::INTER_AREA);
        pipeline::SgbmOptions o = var.o;
        o.num_disparities = std::max(16, (static_cast<int>(o.num_disparities * var.scale) + 15) / 16 * 16);
        const pipeline::SgbmResult r = pipeline::ComputeSgbmDisparity(l2, r2, cv::Mat(), o);
        cv::resize(r.disparity, disp, left.size(), 0, 0, cv::INTER_NEAREST);
        disp /= var.scale;
        ms = r.ms;
      }
      Region rb, rf;
      Fattening fat;  // this pair's
      for (int y = 0; y < disp.rows; ++y)
        for (int x = 0; x < disp.cols; ++x) {
          const bool inb = gt_box.at<uchar>(y, x), inf = gt_floor.at<uchar>(y, x);
          if (!inb && !inf) continue;
          const float g = pair.disp0.at<float>(y, x), d = disp.at<float>(y, x);
          if (!std::isfinite(g)) continue;
          Region& r = inb ? rb : rf;
          r.px += 1;
          if (!std::isfinite(d)) continue;
          r.covered += 1;
          r.abs += std::abs(d - g);
          r.bad1 += std::abs(d - g) > 1.0;
          if (!inb) r.signed_err.push_back(d - g);
          const float dist = dist_box.at<float>(y, x);
          if (inf && dist <= Fattening::kMaxDist) {
            const int k = static_cast<int>(dist);
            fat.matched[k] += 1;
            fat.farther += g - d > 1.0f;
            if (d - g > 1.0f) {
              fat.fat[k] += 1;
              if (beside_box.at<uchar>(y, x)) {
                fat.lateral += 1;
                fat.lateral_occluded += !pair.occlusion_left.empty() && pair.occlusion_left.at<uchar>(y, x) != 0;
                fat.lateral_err.push_back(d - g);
              }
            }
          }
        }
      // The floor's bias: the upper median of its signed errors (rf.covered of them).
      const float bias = rf.covered > 0 ? UpperMedianInPlace(&rf.signed_err) : 0.0f;
      std::lock_guard<std::mutex> lock(mu);
      fattening[vi].Add(fat);
      for (const auto& key : keys) {
        Acc& a = acc[vi][key];
        a.n += 1;
        a.ms += ms;
        if (rb.px > 0) {
          a.box_n += 1;
          a.box_cov += rb.covered / rb.px;
          if (rb.covered > 0) a.box_epe += rb.abs / rb.covered, a.box_bad1 += rb.bad1 / rb.covered;
        }
        if (const double n = fat.Matched(); n > 0)
          a.ring_n += 1, a.ring_fat += fat.Fattened() / n, a.ring_far += fat.farther / n;
        if (rf.px > 0) {
          a.floor_n += 1;
          a.floor_cov += rf.covered / rf.px;
          if (rf.covered > 0)
            a.floor_epe += rf.abs / rf.covered, a.floor_bad1 += rf.bad1 / rf.covered, a.floor_bias.push_back(bias);
        }
      }
    }
  });
  std::printf("# Dense matcher study: %s, %s%zu pairs\n\n", sweep.name.c_str(),
              split.empty() ? "" : (split + " half, ").c_str(), items.size());
  std::printf("%s\n\n", ToMarkdown(CurrentEnvironment(limit.threads())).c_str());
  std::printf("Per pair means: coverage = matched / ground-truth pixels; EPE (px) and bad-1 (%%) over the matched ones. "
              "Box: the true box's pixels; floor: the floor within 0.75 box sizes of its bounding box. Floor bias: "
              "each pair's median of matched minus true disparity over the floor's matched pixels (px), its median "
              "over the pairs (a few pairs' gross mismatches would dominate a mean). Fattened: of the matched floor pixels "
              "within 8 px of the box, the share matched more than 1 px nearer than the truth (the box's disparity "
              "spread over the floor beside it), and, against it, the share matched more than 1 px farther (noise would "
              "make the two alike); per pair means.\n\n");
  std::vector<std::string> all_keys = {"all"};
  {
    std::map<std::string, int> seen;
    for (const auto& m : acc)
      for (const auto& [k, a] : m) seen[k] = 1;
    for (const auto& [k, one] : seen)
      if (k != "all") all_keys.push_back(k);
  }
  for (const auto& key : all_keys) {
    std::printf("## %s\n\n| variant | n | box coverage | box EPE | box bad-1 %% | floor coverage | floor EPE | floor bad-1 %% | "
                "floor bias | fattened %% | farther %% | ms |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
                key.c_str());
    for (size_t vi = 0; vi < variants.size(); ++vi) {
      auto it = acc[vi].find(key);
      if (it == acc[vi].end()) continue;
      Acc& a = it->second;
      const double bias = a.floor_bias.empty() ? NAN : UpperMedianInPlace(&a.floor_bias);
      std::printf("| %s | %.0f | %.3f | %.3f | %.1f | %.3f | %.3f | %.1f | %+.3f | %.1f | %.1f | %.0f |\n",
                  variants[vi].name.c_str(),
                  a.n, a.box_cov / std::max(1.0, a.box_n), a.box_epe / std::max(1.0, a.box_n),
                  100 * a.box_bad1 / std::max(1.0, a.box_n), a.floor_cov / std::max(1.0, a.floor_n),
                  a.floor_epe / std::max(1.0, a.floor_n), 100 * a.floor_bad1 / std::max(1.0, a.floor_n),
                  bias, 100 * a.ring_fat / std::max(1.0, a.ring_n), 100 * a.ring_far / std::max(1.0, a.ring_n),
                  a.ms / std::max(1.0, a.n));
    }
    std::printf("\n");
  }
  std::printf("## Where the fattening lies\n\nThe floor within %d px of the box, pooled over the pairs: per Chebyshev "
              "distance from the box (px), the share of its matched pixels matched more than 1 px nearer than the "
              "truth (of how many matched). Lateral: of those fattened, the share with the box in their own row "
              "(within %d px); occluded: of the lateral ones, the share the right camera cannot see; their error "
              "(matched minus true, px): median and 90th percentile.\n\n| variant |",
              Fattening::kMaxDist, Fattening::kMaxDist);
  for (int k = 1; k <= Fattening::kMaxDist; ++k) std::printf(" %d px |", k);
  std::printf(" lateral %% | occluded %% | error median | error p90 |\n|---|");
  for (int k = 0; k < Fattening::kMaxDist + 4; ++k) std::printf("---|");
  std::printf("\n");
  for (size_t vi = 0; vi < variants.size(); ++vi) {
    Fattening& f = fattening[vi];
    std::printf("| %s |", variants[vi].name.c_str());
    for (int k = 1; k <= Fattening::kMaxDist; ++k)
      std::printf(" %.1f (%.0f) |", 100 * f.fat[k] / std::max(1.0, f.matched[k]), f.matched[k]);
    const double p50 = f.lateral_err.empty() ? NAN : QuantileNearestInPlace(&f.lateral_err, 0.5);
    const double p90 = f.lateral_err.empty() ? NAN : QuantileNearestInPlace(&f.lateral_err, 0.9);
    std::printf(" %.1f | %.1f | %.2f | %.2f |\n", 100 * f.lateral / std::max(1.0, f.Fattened()),
                100 * f.lateral_occluded / std::max(1.0, f.lateral), p50, p90);
  }
  std::printf("\n");
  return 0;
}
