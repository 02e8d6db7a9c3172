#include "eval/disparity_metrics.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/image_io.h"
#include "core/stats.h"

namespace stepover::eval {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

cv::Mat AsFloat(const cv::Mat& m) {
  if (m.type() == CV_32FC1) return m;
  if (m.channels() != 1) throw InputError("", "disparity", "a single-channel disparity map");
  cv::Mat f;
  m.convertTo(f, CV_32F);
  return f;
}

double Pct(long num, long den) { return den > 0 ? 100.0 * num / den : kNaN; }

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}
}  // namespace

void EvalDispOptions::Check() const {
  STEPOVER_CHECK_GE(bad_thresholds.size(), size_t{1});
  for (double t : bad_thresholds) STEPOVER_CHECK_GT(t, 0);
  STEPOVER_CHECK_GE(mask_threshold, 1);
  STEPOVER_CHECK_LE(mask_threshold, 255);
  STEPOVER_CHECK_GE(max_disparity, 0);
  STEPOVER_CHECK_GE(d1_abs, 0);
  STEPOVER_CHECK_GE(d1_rel, 0);
}

double DisparityMetrics::BadValid(double t) const {
  for (size_t i = 0; i < thresholds.size(); ++i)
    if (std::abs(thresholds[i] - t) < 1e-9) return bad_valid[i];
  return kNaN;
}

double DisparityMetrics::BadAll(double t) const {
  for (size_t i = 0; i < thresholds.size(); ++i)
    if (std::abs(thresholds[i] - t) < 1e-9) return bad_all[i];
  return kNaN;
}

DisparityMetrics EvaluateDisparity(const cv::Mat& disp_in, const cv::Mat& gt_in, const cv::Mat& mask,
                                   const EvalDispOptions& options) {
  options.Check();
  const auto t0 = std::chrono::steady_clock::now();
  if (disp_in.size() != gt_in.size())
    throw InputError("", "disparity size",
                     "the ground truth's size " + std::to_string(gt_in.cols) + "x" + std::to_string(gt_in.rows) +
                         ", got " + std::to_string(disp_in.cols) + "x" + std::to_string(disp_in.rows));
  if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != gt_in.size()))
    throw InputError("", "mask", "an 8-bit single-channel mask of the ground truth's size");
  const cv::Mat disp = AsFloat(disp_in), gt = AsFloat(gt_in);

  DisparityMetrics m;
  m.total_pixels = static_cast<long>(gt.total());
  m.thresholds = options.bad_thresholds;
  const size_t nt = m.thresholds.size();
  std::vector<long> bad(nt, 0);
  long d1 = 0;
  double sum = 0, sum2 = 0;
  std::vector<float> errors;
  errors.reserve(gt.total());

  for (int y = 0; y < gt.rows; ++y) {
    const float* g = gt.ptr<float>(y);
    const float* d = disp.ptr<float>(y);
    const uint8_t* k = mask.empty() ? nullptr : mask.ptr<uint8_t>(y);
    for (int x = 0; x < gt.cols; ++x) {
      if (!std::isfinite(g[x])) continue;
      if (k && k[x] < options.mask_threshold) continue;
      ++m.evaluated;
      double v = d[x];
      if (!std::isfinite(v) || (options.negative_is_invalid && v < 0)) continue;  // a hole
      if (options.max_disparity > 0) v = std::clamp(v, 0.0, options.max_disparity);
      ++m.covered;
      const double e = std::abs(v - g[x]);
      for (size_t i = 0; i < nt; ++i)
        if (e > m.thresholds[i]) ++bad[i];
      if (e > options.d1_abs && e > options.d1_rel * std::abs(g[x])) ++d1;
      sum += e;
      sum2 += e * e;
      errors.push_back(static_cast<float>(e));
    }
  }

  const long holes = m.evaluated - m.covered;
  m.coverage = m.evaluated > 0 ? static_cast<double>(m.covered) / m.evaluated : 0.0;
  m.invalid_pct = Pct(holes, m.evaluated);
  for (size_t i = 0; i < nt; ++i) {
    m.bad_valid.push_back(Pct(bad[i], m.covered));
    m.bad_all.push_back(Pct(bad[i] + holes, m.evaluated));
  }
  m.d1_valid = Pct(d1, m.covered);
  m.d1_all = Pct(d1 + holes, m.evaluated);
  m.avgerr = m.covered > 0 ? sum / m.covered : kNaN;
  m.rms = m.covered > 0 ? std::sqrt(sum2 / m.covered) : kNaN;
  std::sort(errors.begin(), errors.end());
  m.a50 = QuantileNearestRank(errors, 0.50);
  m.a90 = QuantileNearestRank(errors, 0.90);
  m.a95 = QuantileNearestRank(errors, 0.95);
  m.a99 = QuantileNearestRank(errors, 0.99);
  m.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return m;
}

nlohmann::json ToJson(const DisparityMetrics& m) {
  nlohmann::json j;
  j["total_pixels"] = m.total_pixels;
  j["evaluated"] = m.evaluated;
  j["covered"] = m.covered;
  j["coverage"] = m.coverage;
  j["invalid_pct"] = Num(m.invalid_pct);
  nlohmann::json b = nlohmann::json::object();
  for (size_t i = 0; i < m.thresholds.size(); ++i) {
    char key[32];
    std::snprintf(key, sizeof key, "%g", m.thresholds[i]);
    b[key] = {{"valid", Num(m.bad_valid[i])}, {"all", Num(m.bad_all[i])}};
  }
  j["bad"] = b;
  j["avgerr"] = Num(m.avgerr);
  j["rms"] = Num(m.rms);
  j["A50"] = Num(m.a50);
  j["A90"] = Num(m.a90);
  j["A95"] = Num(m.a95);
  j["A99"] = Num(m.a99);
  j["d1_valid"] = Num(m.d1_valid);
  j["d1_all"] = Num(m.d1_all);
  j["ms"] = m.ms;
  return j;
}

double InferGroundTruthScale(const std::string& path) {
  const std::string p = Lower(std::filesystem::path(path).generic_string());
  const std::string name = Lower(std::filesystem::path(path).filename().string());
  if (p.find("middlebury2005_2006") != std::string::npos) return 3;
  if (p.find("middlebury2003") != std::string::npos) return 4;
  if (p.find("middlebury2001") != std::string::npos) return name.rfind("truedisp", 0) == 0 ? 16 : 8;
  return 0;
}

namespace {
// PNG or PNM (PGM/PPM) by the first bytes: behind a .png name, OpenCV would decode any
// format it knows (TIFF, JPEG 2000, ...), and those are not ground-truth formats.
void CheckPngOrPnm(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", "a readable file");
  char b[8] = {};
  in.read(b, sizeof b);
  const bool png = in.gcount() == 8 && std::memcmp(b, "\x89PNG\r\n\x1a\n", 8) == 0;
  const bool pnm = in.gcount() >= 2 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6';
  if (!png && !pnm) throw InputError(path, "", "a PNG or PGM/PPM file (by its first bytes)");
}
}  // namespace

cv::Mat LoadGroundTruthDisparity(const std::string& path, double scale) {
  const std::string ext = Lower(std::filesystem::path(path).extension().string());
  if (ext == ".pfm") {
    cv::Mat d = ReadPfm(path);
    // NaN is not a disparity: treat it as unknown like inf.
    cv::Mat nan = d != d;
    d.setTo(std::numeric_limits<float>::infinity(), nan);
    return d;
  }
  if (ext != ".png" && ext != ".pgm" && ext != ".ppm")
    throw InputError(path, "", "a disparity file (.pfm, or integer .png/.pgm/.ppm with a scale)");
  if (scale <= 0) scale = InferGroundTruthScale(path);
  if (scale <= 0)
    throw InputError(path, "scale",
                     "a scale factor for integer disparity (--scale: 16 tsukuba, 8 Middlebury 2001, 4 2003, "
                     "3 2005/06 third size, 256 KITTI)");
  CheckPngOrPnm(path);
  cv::Mat raw = ReadImage(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
  if (raw.empty() || raw.channels() != 1 || (raw.depth() != CV_8U && raw.depth() != CV_16U))
    throw InputError(path, "", "an 8- or 16-bit integer disparity image");
  cv::Mat d;
  raw.convertTo(d, CV_32F, 1.0 / scale);
  d.setTo(std::numeric_limits<float>::infinity(), raw == 0);  // 0 = unknown in every integer convention
  return d;
}

cv::Mat LoadEvalMask(const std::string& path) {
  CheckPngOrPnm(path);
  cv::Mat m = ReadImage(path, cv::IMREAD_GRAYSCALE);
  if (m.empty() || m.type() != CV_8UC1) throw InputError(path, "", "an 8-bit mask image (255 = evaluate)");
  return m;
}

}  // namespace stepover::eval
