#include "eval/real_data.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/image_io.h"
#include "core/progress.h"
#include "eval/real_stereo.h"

namespace stepover::eval {

namespace fs = std::filesystem;

namespace {

bool Wants(const std::string& datasets, const std::string& name) {
  if (datasets == "all") return true;
  std::stringstream ss(datasets);
  std::string item;
  while (std::getline(ss, item, ','))
    if (item == name) return true;
  return false;
}

std::vector<std::string> SortedSubdirs(const fs::path& dir) {
  std::vector<std::string> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_directory()) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

cv::Mat ToBgr8(const cv::Mat& img) {
  cv::Mat out = img;
  if (out.channels() == 1) cv::cvtColor(out, out, cv::COLOR_GRAY2BGR);
  if (out.channels() == 4) cv::cvtColor(out, out, cv::COLOR_BGRA2BGR);
  if (out.depth() == CV_16U) out.convertTo(out, CV_8U, 1.0 / 257.0);
  return out;
}

std::string Fmt(const char* f, double v) {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

const char* MethodLabel(const std::string& m) {
  if (m == "grow") return "grow (paper: SIFT seeds + region growing)";
  if (m == "opencv-sgbm") return "opencv-sgbm (cv::StereoSGBM 3WAY, block 5)";
  if (m == "sgbm") return "sgbm (robust method's wrapper: 3way, block 5, LR check, edge cleaning)";
  return m.c_str();
}

}  // namespace

std::vector<RealPair> ListRealPairs(const std::string& data_dir, const std::string& datasets) {
  std::vector<RealPair> pairs;
  const fs::path root(data_dir);
  if (Wants(datasets, "middlebury2014Q")) {
    const fs::path d = root / "middlebury2014_MiddEval3_trainingQ";
    for (const auto& s : SortedSubdirs(d)) {
      RealPair p;
      p.dataset = "middlebury2014Q";
      p.scene = s;
      p.left = (d / s / "im0.png").string();
      p.right = (d / s / "im1.png").string();
      p.gt = (d / s / "disp0GT.pfm").string();
      p.mask = (d / s / "mask0nocc.png").string();
      p.ndisp = ReadMiddleburyCalibTxt((d / s / "calib.txt").string()).ndisp;
      pairs.push_back(p);
    }
  }
  if (Wants(datasets, "middlebury2003")) {
    const fs::path d = root / "middlebury2003";
    for (const auto& s : SortedSubdirs(d)) {
      RealPair p;
      p.dataset = "middlebury2003";
      p.scene = s;
      p.left = (d / s / "im2.png").string();
      p.right = (d / s / "im6.png").string();
      p.gt = (d / s / "disp2.png").string();
      p.gt_scale = 4;  // quarter-pixel disparity, 0 = unknown
      p.ndisp = 64;
      pairs.push_back(p);
    }
  }
  if (Wants(datasets, "middlebury2005_06")) {
    const fs::path d = root / "middlebury2005_2006_thirdsize";
    for (const auto& s : SortedSubdirs(d)) {
      RealPair p;
      p.dataset = "middlebury2005_06";
      p.scene = s;
      p.left = (d / s / "view1.png").string();
      p.right = (d / s / "view5.png").string();
      p.gt = (d / s / "disp1.png").string();
      p.gt_scale = 3;  // third size, 0 = unknown
      p.ndisp = 96;    // the encoding's bound: 255 / 3 = 85 px
      pairs.push_back(p);
    }
  }
  if (Wants(datasets, "middlebury2001")) {
    const fs::path d = root / "middlebury2001";
    for (const auto& s : SortedSubdirs(d)) {
      RealPair p;
      p.dataset = "middlebury2001";
      p.scene = s;
      if (s == "tsukuba") {
        p.left = (d / s / "scene1.row3.col3.ppm").string();
        p.right = (d / s / "scene1.row3.col4.ppm").string();
        p.gt = (d / s / "truedisp.row3.col3.pgm").string();
        p.gt_scale = 16;
      } else {
        p.left = (d / s / "im2.ppm").string();
        p.right = (d / s / "im6.ppm").string();
        p.gt = (d / s / "disp2.pgm").string();
        p.gt_scale = 8;
      }
      p.ndisp = 32;  // the encoding's bound: 255 / 8 < 32 px (tsukuba 255 / 16)
      pairs.push_back(p);
    }
  }
  if (Wants(datasets, "eth3d")) {
    const fs::path d = root / "eth3d_two_view";
    for (const auto& s : SortedSubdirs(d)) {
      RealPair p;
      p.dataset = "eth3d";
      p.scene = s;
      p.left = (d / s / "im0.png").string();
      p.right = (d / s / "im1.png").string();
      p.gt = (d / s / "disp0.pfm").string();
      p.ndisp = 64;  // calib.txt's ndisp is the image width (no bound); low-res GT stays below 64
      pairs.push_back(p);
    }
  }
  return pairs;
}

LoadedRealPair LoadRealPair(const RealPair& p) {
  LoadedRealPair l;
  l.left = ToBgr8(ReadImage(p.left));
  l.right = ToBgr8(ReadImage(p.right));
  if (l.left.size() != l.right.size()) throw InputError(p.right, "", "the size of " + p.left);
  l.gt = LoadGroundTruthDisparity(p.gt, p.gt_scale);
  if (l.gt.size() != l.left.size()) throw InputError(p.gt, "", "the size of " + p.left);
  if (!p.mask.empty()) {
    l.mask = LoadEvalMask(p.mask);
    if (l.mask.size() != l.left.size()) throw InputError(p.mask, "", "the size of " + p.left);
  } else {
    l.mask = cv::Mat(l.left.size(), CV_8UC1, cv::Scalar(255));
  }
  return l;
}

void RealEvalOptions::Check() const {
  if (methods.empty()) throw InputError("--methods", "", "at least one of grow, opencv-sgbm, sgbm");
  for (const std::string& m : methods)
    if (m != "grow" && m != "opencv-sgbm" && m != "sgbm") throw InputError("--methods", m, "one of grow, opencv-sgbm, sgbm");
  STEPOVER_CHECK_GE(block_size, 1);
  STEPOVER_CHECK_EQ(block_size % 2, 1);
  STEPOVER_CHECK_LE(block_size, 11);
}

std::vector<RealPairResult> EvaluateRealPairs(const std::vector<RealPair>& pairs, const RealEvalOptions& options) {
  options.Check();
  std::vector<RealPairResult> results;
  Progress::SetGloballyEnabled(options.progress);
  Progress progress("eval-real", static_cast<long>(pairs.size() * options.methods.size()), "runs");
  for (const RealPair& p : pairs) {
    const LoadedRealPair l = LoadRealPair(p);
    RealPairResult r;
    r.pair = p;
    for (const std::string& method : options.methods) {
      StereoMatcherOptions mo;
      mo.method = method;
      mo.ndisp = p.ndisp;
      mo.block_size = options.block_size;
      const StereoMatcherResult m = RunStereoMatcher(l.left, l.right, mo);
      MatcherScore s;
      s.metrics = EvaluateDisparity(m.disparity, l.gt, l.mask);
      s.ms = m.ms;
      s.figures = m.figures;
      r.scores[method] = s;
      progress.Add();
    }
    results.push_back(std::move(r));
  }
  progress.Finish();
  return results;
}

StereoCalibrationResult CalibrateChessboardSet(const std::string& data_dir) {
  const std::string dir = (fs::path(data_dir) / "opencv_stereo_chessboard").string();
  if (!fs::is_directory(dir)) throw InputError(dir, "", "OpenCV's stereo chessboard set (left*.jpg, right*.jpg)");
  std::vector<cv::String> l, r;
  cv::glob(dir + "/left*.jpg", l, false);
  cv::glob(dir + "/right*.jpg", r, false);
  StereoCalibrationOptions o;
  o.board = cv::Size(9, 6);
  o.square = 0.03;
  return CalibrateStereo(std::vector<std::string>(l.begin(), l.end()),
                                   std::vector<std::string>(r.begin(), r.end()), o);
}

std::string RealReportMarkdown(const std::vector<RealPairResult>& results, const RealEvalOptions& options,
                               const StereoCalibrationResult* calib, const std::string& environment_md) {
  std::ostringstream o;
  o << "# Real data: the dense matchers on Middlebury and ETH3D, the calibration on OpenCV's chessboards\n\n"
    << "Generated by `stepover eval-real` (eval/real_data.cc). Ground truth and conventions: "
       "`shared/data/real/SOURCES.md`. Scores from `eval/disparity_metrics.h` (Middlebury SDK definitions): "
       "**bad-2 cov** = % of the pixels the matcher covers with |d - gt| > 2 px; **bad-2 all** = the same "
       "over every evaluated pixel with holes counted bad; **avgerr** (px) over covered pixels; **cov** = "
       "covered / evaluated. Evaluated pixels: non-occluded (`mask0nocc.png` = 255) with known GT for "
       "Middlebury 2014; known GT (0 = unknown) for 2003 (no occlusion mask shipped); known GT (inf = "
       "unknown) for ETH3D; every pixel with known GT (occluded ones included; no masks shipped) for 2001 and "
       "2005/06. Disparity search [0, ndisp): calib.txt's ndisp for 2014, 64 for 2003 and ETH3D, the GT "
       "encoding's bound for 2001 (32) and 2005/06 (96). "
       "No disparity is clipped or interpolated. **ms** = matching time (wall clock) with the thread count listed under Machine.\n\n";
  o << "Methods:\n";
  for (const auto& m : options.methods) o << "- " << MethodLabel(m) << "\n";
  o << "\n";

  std::vector<std::string> datasets;
  for (const auto& r : results)
    if (std::find(datasets.begin(), datasets.end(), r.pair.dataset) == datasets.end())
      datasets.push_back(r.pair.dataset);
  for (const auto& ds : datasets) {
    o << "## " << ds << "\n\n| scene | ndisp |";
    for (const auto& m : options.methods) o << " " << m << " bad-2 cov | bad-2 all | avgerr | cov % | ms |";
    o << "\n|---|---:|";
    for (size_t i = 0; i < options.methods.size(); ++i) o << "---:|---:|---:|---:|---:|";
    o << "\n";
    std::map<std::string, std::vector<double>> sums;  // method -> 5 sums
    int n = 0;
    for (const auto& r : results) {
      if (r.pair.dataset != ds) continue;
      ++n;
      o << "| " << r.pair.scene << " | " << r.pair.ndisp << " |";
      for (const auto& m : options.methods) {
        const MatcherScore& s = r.scores.at(m);
        const double v[5] = {s.metrics.BadValid(2.0), s.metrics.BadAll(2.0), s.metrics.avgerr,
                             100.0 * s.metrics.coverage, s.ms};
        auto& acc = sums[m];
        acc.resize(5, 0.0);
        for (int i = 0; i < 5; ++i) acc[i] += v[i];
        o << " " << Fmt("%.2f", v[0]) << " | " << Fmt("%.2f", v[1]) << " | " << Fmt("%.3f", v[2]) << " | "
          << Fmt("%.1f", v[3]) << " | " << Fmt("%.0f", v[4]) << " |";
      }
      o << "\n";
    }
    o << "| **mean** | |";
    for (const auto& m : options.methods) {
      const auto& a = sums[m];
      o << " **" << Fmt("%.2f", a[0] / n) << "** | **" << Fmt("%.2f", a[1] / n) << "** | " << Fmt("%.3f", a[2] / n)
        << " | " << Fmt("%.1f", a[3] / n) << " | " << Fmt("%.0f", a[4] / n) << " |";
    }
    o << "\n\n";
  }

  if (calib) {
    const CalibrationReference ref;
    const StereoCalib& c = calib->calib;
    o << "## Calibration: OpenCV's stereo chessboard set (9x6, 30 mm) against Bouguet's result\n\n"
      << "`stepover calibrate` (core/stereo_calibration.cc): RMS reprojection **" << Fmt("%.3f", calib->rms)
      << " px** (per camera " << Fmt("%.3f", calib->rms_left) << " / " << Fmt("%.3f", calib->rms_right) << "), "
      << calib->pairs_used << " of " << calib->pairs.size() << " pairs used.\n\n"
      << "| parameter | ours | Bouguet | difference |\n|---|---:|---:|---:|\n";
    auto row = [&](const char* name, double ours, double theirs, bool pct) {
      o << "| " << name << " | " << Fmt("%.2f", ours) << " | " << Fmt("%.2f", theirs) << " | "
        << (pct ? Fmt("%+.2f %%", 100.0 * (ours - theirs) / theirs) : Fmt("%+.2f", ours - theirs)) << " |\n";
    };
    row("left fx (px)", c.K1(0, 0), ref.left_fx, true);
    row("left fy (px)", c.K1(1, 1), ref.left_fy, true);
    row("left cx (px)", c.K1(0, 2), ref.left_cx, false);
    row("left cy (px)", c.K1(1, 2), ref.left_cy, false);
    row("right fx (px)", c.K2(0, 0), ref.right_fx, true);
    row("right fy (px)", c.K2(1, 1), ref.right_fy, true);
    row("right cx (px)", c.K2(0, 2), ref.right_cx, false);
    row("right cy (px)", c.K2(1, 2), ref.right_cy, false);
    row("Tx (mm)", c.T[0] * 1e3, ref.tx_mm, false);
    row("Ty (mm)", c.T[1] * 1e3, ref.ty_mm, false);
    row("Tz (mm)", c.T[2] * 1e3, ref.tz_mm, false);
    const double ref_b = std::sqrt(ref.tx_mm * ref.tx_mm + ref.ty_mm * ref.ty_mm + ref.tz_mm * ref.tz_mm);
    row("baseline |T| (mm)", cv::norm(c.T) * 1e3, ref_b, true);
    o << "\nPairs:\n\n| left | used | pair RMS (px) | reason |\n|---|---|---:|---|\n";
    for (const auto& p : calib->pairs)
      o << "| " << fs::path(p.left).filename().string() << " | " << (p.used ? "yes" : "no") << " | "
        << Fmt("%.3f", p.rms) << " | " << p.reason << " |\n";
    o << "\n";
  }
  o << "## Machine\n\n" << environment_md << "\n";
  return o.str();
}

nlohmann::json RealResultsToJson(const std::vector<RealPairResult>& results,
                                 const StereoCalibrationResult* calibration) {
  nlohmann::json j;
  j["pairs"] = nlohmann::json::array();
  for (const auto& r : results) {
    nlohmann::json p = {{"dataset", r.pair.dataset}, {"scene", r.pair.scene}, {"ndisp", r.pair.ndisp}};
    for (const auto& [m, s] : r.scores) p["methods"][m] = {{"metrics", ToJson(s.metrics)}, {"ms", s.ms}, {"figures", s.figures}};
    j["pairs"].push_back(p);
  }
  if (calibration) j["calibration"] = calibration->ToJson();
  return j;
}

}  // namespace stepover::eval
