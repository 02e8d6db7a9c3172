#include "eval/real_stereo.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <map>
#include <sstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/module.h"
#include "eval/opencv_peers.h"
#include "pipeline/paper/sparse_matching.h"
#include "pipeline/stereo/region_growing.h"
#include "pipeline/stereo/sgbm_disparity.h"

namespace stepover::eval {

namespace {
using internal::Gray;
using internal::kInf;
using internal::Ms;
using internal::SixteenMultiple;

cv::Matx33d ParseK(const std::string& path, const std::string& key, std::string v) {
  for (char& c : v)
    if (c == '[' || c == ']' || c == ';' || c == ',') c = ' ';
  std::istringstream in(v);
  cv::Matx33d K;
  for (int i = 0; i < 9; ++i)
    if (!(in >> K.val[i])) throw InputError(path, key, "a 3x3 matrix '[f 0 cx; 0 f cy; 0 0 1]'");
  if (!cv::checkRange(K)) throw InputError(path, key, "a 3x3 matrix of finite numbers");
  if (K(0, 0) <= 0 || K(1, 1) <= 0) throw InputError(path, key, "a positive focal length");
  return K;
}

// A finite number, the whole value (std::stod alone takes "12abc" as 12, "nan" as NaN).
double ParseNumber(const std::string& path, const std::string& key, const std::string& v) {
  size_t used = 0;
  double d = NAN;
  try {
    d = std::stod(v, &used);
  } catch (const std::exception&) {
  }
  if (used != v.size() || !std::isfinite(d)) throw InputError(path, key, "a finite number, got \"" + v + "\"");
  return d;
}

// An integer in [lo, hi] (calib.txt writes sizes and ranges as integers).
int ParseInt(const std::string& path, const std::string& key, const std::string& v, int lo, int hi) {
  const double d = ParseNumber(path, key, v);
  if (d != std::floor(d) || d < lo || d > hi)
    throw InputError(path, key, "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + v);
  return static_cast<int>(d);
}

StereoMatcherResult RunOpenCvSgbm(const cv::Mat& left, const cv::Mat& right, const StereoMatcherOptions& o) {
  StereoMatcherResult r;
  const auto t0 = std::chrono::steady_clock::now();
  const int cn = left.channels();
  const int b = o.block_size;
  const int nd = SixteenMultiple(o.ndisp);
  auto sgbm = cv::StereoSGBM::create(0, nd, b, 8 * cn * b * b, 32 * cn * b * b, 1, 63, 10, 100, 32,
                                     cv::StereoSGBM::MODE_SGBM_3WAY);
  cv::Mat raw;
  sgbm->compute(left, right, raw);  // CV_16S, 4 fractional bits, (min_disp - 1) * 16 = invalid
  raw.convertTo(r.disparity, CV_32F, 1.0 / 16.0);
  r.disparity.setTo(kInf, raw < 0);
  r.ms = Ms(t0);
  r.figures = {{"num_disparities", nd}, {"block_size", b}, {"valid", cv::countNonZero(raw >= 0)}};
  return r;
}

StereoMatcherResult RunProjectSgbm(const cv::Mat& left, const cv::Mat& right, const StereoMatcherOptions& o) {
  pipeline::SgbmOptions so;
  so.num_disparities = SixteenMultiple(o.ndisp);
  so.block_size = o.block_size;
  so.mode = "3way";
  StereoMatcherResult r;
  const auto t0 = std::chrono::steady_clock::now();
  pipeline::SgbmResult s = pipeline::ComputeSgbmDisparity(left, right, cv::Mat(), so);
  r.ms = Ms(t0);
  r.disparity = s.disparity;
  r.figures = s.Figures();
  return r;
}

}  // namespace

pipeline::RegionGrowingOptions FullFrameGrowing() {
  pipeline::RegionGrowingOptions go;
  go.window_radius = 3;
  go.min_zncc = 0.6;
  go.min_texture = 0.5;
  return go;
}

namespace {
StereoMatcherResult RunGrow(const cv::Mat& left, const cv::Mat& right, const StereoMatcherOptions& o) {
  StereoMatcherResult r;
  const auto t0 = std::chrono::steady_clock::now();
  const cv::Mat gl = Gray(left), gr = Gray(right);
  // Seeds: SIFT matches over the whole frame, constrained to the rectified rows and the
  // disparity range (paper sec. IV.A), at SIFT's own contrast threshold (the obstacle
  // method's 0.002 finds weak blobs on a small box; over a full frame it only costs time),
  // then ZNCC grid seeds (every 8 px) where SIFT finds nothing: regions the growth cannot
  // reach from a SIFT seed (a wall, a table top) get their own.
  pipeline::SparseMatchingOptions so;
  so.min_disparity = 0;
  so.max_disparity = o.ndisp;
  so.contrast_threshold = 0.04;
  const pipeline::SparseMatchingResult sparse = pipeline::MatchSparse(gl, gr, cv::Mat(), cv::Mat(), so);
  std::vector<pipeline::DenseSeed> seeds;
  seeds.reserve(sparse.inliers.size());
  for (const auto& m : sparse.inliers) seeds.push_back({m.left, m.disparity});
  pipeline::GridSeedOptions g;
  g.step = 8;
  g.window_radius = 4;
  g.mask_margin = 0;
  const std::vector<pipeline::DenseSeed> grid =
      pipeline::GridSeeds(gl, gr, cv::Mat(), [](int, int) { return 0.0; }, o.ndisp - 1, g);
  seeds.insert(seeds.end(), grid.begin(), grid.end());
  // Region growing (paper sec. V) over the full frame (empty mask), with the full-frame
  // settings (FullFrameGrowing): a 7x7 window, accepting ZNCC >= 0.6, texture >= 0.5.
  pipeline::RegionGrowingOptions go = FullFrameGrowing();
  go.min_disparity = 0;
  go.max_disparity = o.ndisp;
  const pipeline::RegionGrowingResult dense = pipeline::GrowRegions(gl, gr, cv::Mat(), seeds, go);
  r.ms = Ms(t0);
  r.disparity = dense.disparity;
  r.figures = {{"sparse", sparse.Figures()}, {"grid_seeds", grid.size()}, {"dense", dense.Figures()}};
  return r;
}
}  // namespace

MiddleburyCalib ReadMiddleburyCalibTxt(const std::string& path) {
  const std::string text = ReadFile(path);
  std::map<std::string, std::string> kv;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const size_t eq = line.find('=');
    if (eq == std::string::npos) continue;
    auto trim = [](std::string s) {
      s.erase(0, s.find_first_not_of(" \t\r"));
      s.erase(s.find_last_not_of(" \t\r") + 1);
      return s;
    };
    kv[trim(line.substr(0, eq))] = trim(line.substr(eq + 1));
  }
  auto need = [&](const char* key) -> const std::string& {
    auto it = kv.find(key);
    if (it == kv.end()) throw InputError(path, key, "a value (Middlebury calib.txt)");
    return it->second;
  };
  const cv::Matx33d K0 = ParseK(path, "cam0", need("cam0"));
  const cv::Matx33d K1 = ParseK(path, "cam1", need("cam1"));
  const double baseline_mm = ParseNumber(path, "baseline", need("baseline"));
  if (baseline_mm <= 0) throw InputError(path, "baseline", "a positive baseline (mm)");
  MiddleburyCalib mc;
  StereoCalib& c = mc.calib;
  c.image_width = ParseInt(path, "width", need("width"), 1, 1 << 20);
  c.image_height = ParseInt(path, "height", need("height"), 1, 1 << 20);
  c.K1 = K0;
  c.K2 = K1;
  const double f = K0(0, 0), B = baseline_mm / 1000.0;
  c.R = cv::Matx33d::eye();
  c.T = cv::Vec3d(-B, 0, 0);
  c.P1 = cv::Matx34d(f, 0, K0(0, 2), 0, 0, K0(1, 1), K0(1, 2), 0, 0, 0, 1, 0);
  c.P2 = cv::Matx34d(f, 0, K1(0, 2), -f * B, 0, K1(1, 1), K1(1, 2), 0, 0, 0, 1, 0);
  // cv::stereoRectify's Q with Tx = -B and cx' = cam1's cx (doffs = cx' - cx).
  c.Q = cv::Matx44d(1, 0, 0, -K0(0, 2), 0, 1, 0, -K0(1, 2), 0, 0, 0, f, 0, 0, 1.0 / B,
                    (K0(0, 2) - K1(0, 2)) / -B);
  if (kv.count("ndisp")) mc.ndisp = ParseInt(path, "ndisp", kv["ndisp"], 0, 1 << 20);
  if (kv.count("vmin")) mc.vmin = ParseNumber(path, "vmin", kv["vmin"]);
  if (kv.count("vmax")) mc.vmax = ParseNumber(path, "vmax", kv["vmax"]);
  return mc;
}

MiddleburyCalib ReadAnyCalib(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".txt") return ReadMiddleburyCalibTxt(path);
  if (ext == ".yml" || ext == ".yaml" || ext == ".xml") {
    MiddleburyCalib mc;
    mc.calib = ReadCalibYml(path);
    return mc;
  }
  throw InputError(path, "", "a calib.yml (contract) or Middlebury calib.txt");
}

void StereoMatcherOptions::Check() const {
  if (method != "grow" && method != "sgbm" && method != "opencv-sgbm" && method != "opencv-sgbm-wls" &&
      method != "opencv-qds")
    throw InputError("--method", method, "one of grow, sgbm, opencv-sgbm, opencv-sgbm-wls, opencv-qds");
  if (ndisp < 1 || ndisp > 4096) throw InputError("--ndisp", std::to_string(ndisp), "a range in 1..4096 px");
  if (block_size < 1 || block_size % 2 == 0 || block_size > 11)
    throw InputError("--block", std::to_string(block_size), "an odd block size in 1..11");
}

const OpencvPeersApi& OpencvPeers() {
  static const OpencvPeersApi& api = ModuleApi<OpencvPeersApi>("stepover-opencv.so", "stepover_opencv_peers_api");
  return api;
}

StereoMatcherResult RunStereoMatcher(const cv::Mat& left, const cv::Mat& right, const StereoMatcherOptions& options) {
  options.Check();
  if (left.empty() || right.empty() || left.size() != right.size() || left.type() != right.type())
    throw InputError("", "left/right", "two non-empty images of the same size and type");
  if (left.depth() != CV_8U || (left.channels() != 1 && left.channels() != 3))
    throw InputError("", "left/right", "8-bit grey or BGR images");
  if (options.method == "opencv-sgbm") return RunOpenCvSgbm(left, right, options);
  // The contrib peers live in the lazily loaded module (eval/opencv_peers.h).
  if (options.method == "opencv-sgbm-wls") return OpencvPeers().sgbm_wls(left, right, options);
  if (options.method == "opencv-qds") return OpencvPeers().quasi_dense(left, right, options);
  if (options.method == "sgbm") return RunProjectSgbm(left, right, options);
  return RunGrow(left, right, options);
}

}  // namespace stepover::eval
