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
#include <opencv2/stereo/quasi_dense_stereo.hpp>
#include <opencv2/ximgproc/disparity_filter.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "pipeline/paper/sparse_matching.h"
#include "pipeline/stereo/region_growing.h"
#include "pipeline/stereo/sgbm_disparity.h"

namespace stepover::eval {

namespace {
constexpr float kInf = std::numeric_limits<float>::infinity();

double Ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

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

int SixteenMultiple(int n) { return std::max(16, (n + 15) / 16 * 16); }

cv::Mat Gray(const cv::Mat& img) {
  if (img.channels() == 1) return img;
  cv::Mat g;
  cv::cvtColor(img, g, cv::COLOR_BGR2GRAY);
  return g;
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

// OpenCV's disparity_filtering sample (ximgproc), its SGBM defaults: a left and a right
// SGBM_3WAY matcher (window 3, P1 = 24 w^2, P2 = 96 w^2, preFilterCap 63), the WLS filter
// (lambda 8000, sigma_color 1.5) guided by the left image, with the left-right confidence.
StereoMatcherResult RunOpenCvSgbmWls(const cv::Mat& left, const cv::Mat& right, const StereoMatcherOptions& o) {
  StereoMatcherResult r;
  const auto t0 = std::chrono::steady_clock::now();
  const int w = 3;
  const int nd = SixteenMultiple(o.ndisp);
  cv::Ptr<cv::StereoSGBM> left_matcher = cv::StereoSGBM::create(0, nd, w);
  left_matcher->setP1(24 * w * w);
  left_matcher->setP2(96 * w * w);
  left_matcher->setPreFilterCap(63);
  left_matcher->setMode(cv::StereoSGBM::MODE_SGBM_3WAY);
  cv::Ptr<cv::ximgproc::DisparityWLSFilter> wls = cv::ximgproc::createDisparityWLSFilter(left_matcher);
  cv::Ptr<cv::StereoMatcher> right_matcher = cv::ximgproc::createRightMatcher(left_matcher);
  cv::Mat left_disp, right_disp, filtered;
  left_matcher->compute(left, right, left_disp);
  right_matcher->compute(right, left, right_disp);
  wls->setLambda(8000.0);
  wls->setSigmaColor(1.5);
  wls->filter(left_disp, left, filtered, right_disp);  // CV_16S, 4 fractional bits
  filtered.convertTo(r.disparity, CV_32F, 1.0 / 16.0);
  r.disparity.setTo(kInf, filtered < 0);
  r.ms = Ms(t0);
  r.figures = {{"num_disparities", nd}, {"window", w}, {"lambda", 8000.0}, {"sigma_color", 1.5},
               {"valid", cv::countNonZero(filtered >= 0)}};
  return r;
}

// OpenCV contrib's cv::stereo::QuasiDenseStereo with its default parameters (LK-tracked
// GFTT seeds, best-first ZNCC propagation): the library's own seed-and-grow peer of the
// paper's matcher. Its disparity map holds |p_left - p_right| (NaN = no match): the
// signed horizontal disparity is taken from the dense matches instead, with no
// constraint added (a match off the row keeps its x difference).
StereoMatcherResult RunQuasiDense(const cv::Mat& left, const cv::Mat& right, const StereoMatcherOptions& o) {
  StereoMatcherResult r;
  const auto t0 = std::chrono::steady_clock::now();
  const cv::Mat gl = Gray(left), gr = Gray(right);
  cv::Ptr<cv::stereo::QuasiDenseStereo> qds = cv::stereo::QuasiDenseStereo::create(gl.size());
  qds->process(gl, gr);
  std::vector<cv::stereo::MatchQuasiDense> dense, sparse;
  qds->getDenseMatches(dense);
  qds->getSparseMatches(sparse);
  r.disparity = cv::Mat(gl.size(), CV_32F, cv::Scalar(kInf));
  int valid = 0, off_range = 0;
  for (const auto& m : dense) {
    if (m.p0.x < 0 || m.p0.y < 0 || m.p0.x >= gl.cols || m.p0.y >= gl.rows) continue;
    const float d = static_cast<float>(m.p0.x - m.p1.x);
    if (d < 0 || d >= o.ndisp) {  // outside the searched range: the other matchers cannot answer it
      ++off_range;
      continue;
    }
    float& out = r.disparity.at<float>(m.p0.y, m.p0.x);
    if (!std::isfinite(out)) ++valid;
    out = d;
  }
  r.ms = Ms(t0);
  r.figures = {{"seeds", sparse.size()}, {"dense_matches", dense.size()}, {"valid", valid}, {"off_range", off_range}};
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

StereoMatcherResult RunStereoMatcher(const cv::Mat& left, const cv::Mat& right, const StereoMatcherOptions& options) {
  options.Check();
  if (left.empty() || right.empty() || left.size() != right.size() || left.type() != right.type())
    throw InputError("", "left/right", "two non-empty images of the same size and type");
  if (left.depth() != CV_8U || (left.channels() != 1 && left.channels() != 3))
    throw InputError("", "left/right", "8-bit grey or BGR images");
  if (options.method == "opencv-sgbm") return RunOpenCvSgbm(left, right, options);
  if (options.method == "opencv-sgbm-wls") return RunOpenCvSgbmWls(left, right, options);
  if (options.method == "opencv-qds") return RunQuasiDense(left, right, options);
  if (options.method == "sgbm") return RunProjectSgbm(left, right, options);
  return RunGrow(left, right, options);
}

}  // namespace stepover::eval
