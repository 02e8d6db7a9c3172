#include "core/stereo_calibration.h"

#include <chrono>
#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>  // the IMREAD_* flags only: the codecs are core/image_io.h
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/image_io.h"

namespace stepover {

namespace {

using Corners = std::vector<cv::Point2f>;

cv::Mat ToGray(const cv::Mat& img) {
  cv::Mat g;
  if (img.channels() == 3)
    cv::cvtColor(img, g, cv::COLOR_BGR2GRAY);
  else if (img.channels() == 4)
    cv::cvtColor(img, g, cv::COLOR_BGRA2GRAY);
  else
    g = img;
  if (g.depth() != CV_8U) g.convertTo(g, CV_8U, g.depth() == CV_16U ? 1.0 / 257.0 : 1.0);
  return g;
}

// Chessboard corners with sub-pixel refinement (OpenCV stereo_calib sample's settings).
bool FindCorners(const cv::Mat& gray, const StereoCalibrationOptions& o, Corners* corners) {
  const bool found = cv::findChessboardCorners(gray, o.board, *corners,
                                               cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
  if (!found) return false;
  const int w = o.subpix_half_window;
  cv::cornerSubPix(gray, *corners, cv::Size(w, w), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.01));
  return true;
}

std::vector<cv::Point3f> BoardPoints(const StereoCalibrationOptions& o) {
  std::vector<cv::Point3f> pts;
  for (int r = 0; r < o.board.height; ++r)
    for (int c = 0; c < o.board.width; ++c)
      pts.emplace_back(static_cast<float>(c * o.square), static_cast<float>(r * o.square), 0.f);
  return pts;
}

struct JointFit {
  double rms = 0;
  cv::Mat K1, D1, K2, D2, R, T, per_view;
  double rms_left = 0, rms_right = 0;
};

JointFit Fit(const std::vector<Corners>& left, const std::vector<Corners>& right, const cv::Size& size,
             const StereoCalibrationOptions& o) {
  const std::vector<std::vector<cv::Point3f>> object(left.size(), BoardPoints(o));
  const int dist_flags = o.fix_k3 ? cv::CALIB_FIX_K3 : 0;
  const cv::TermCriteria crit(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-6);
  JointFit f;
  std::vector<cv::Mat> rvecs, tvecs;
  // Per-camera intrinsics first: a good start for the joint fit.
  f.rms_left = cv::calibrateCamera(object, left, size, f.K1, f.D1, rvecs, tvecs, dist_flags, crit);
  f.rms_right = cv::calibrateCamera(object, right, size, f.K2, f.D2, rvecs, tvecs, dist_flags, crit);
  cv::Mat E, F;
  f.rms = cv::stereoCalibrate(object, left, right, f.K1, f.D1, f.K2, f.D2, size, f.R, f.T, E, F, f.per_view,
                              cv::CALIB_USE_INTRINSIC_GUESS | dist_flags, crit);
  return f;
}

}  // namespace

void StereoCalibrationOptions::Check() const {
  STEPOVER_CHECK_GE(board.width, 2);
  STEPOVER_CHECK_GE(board.height, 2);
  STEPOVER_CHECK_GT(square, 0);
  STEPOVER_CHECK_GE(subpix_half_window, 1);
  STEPOVER_CHECK_GT(max_pair_rms, 0);
  STEPOVER_CHECK_MSG(alpha == -1 || (alpha >= 0 && alpha <= 1), "alpha = " + std::to_string(alpha));
}

nlohmann::json StereoCalibrationResult::ToJson() const {
  nlohmann::json j;
  j["rms"] = rms;
  j["rms_left"] = rms_left;
  j["rms_right"] = rms_right;
  j["pairs_used"] = pairs_used;
  j["pairs"] = nlohmann::json::array();
  for (const auto& p : pairs)
    j["pairs"].push_back({{"left", p.left}, {"right", p.right}, {"used", p.used}, {"reason", p.reason}, {"rms", p.rms}});
  const StereoCalib& c = calib;
  j["left"] = {{"fx", c.K1(0, 0)}, {"fy", c.K1(1, 1)}, {"cx", c.K1(0, 2)}, {"cy", c.K1(1, 2)},
               {"dist", std::vector<double>(c.D1.begin<double>(), c.D1.end<double>())}};
  j["right"] = {{"fx", c.K2(0, 0)}, {"fy", c.K2(1, 1)}, {"cx", c.K2(0, 2)}, {"cy", c.K2(1, 2)},
                {"dist", std::vector<double>(c.D2.begin<double>(), c.D2.end<double>())}};
  j["T_mm"] = {c.T[0] * 1000.0, c.T[1] * 1000.0, c.T[2] * 1000.0};
  cv::Mat om;
  cv::Rodrigues(cv::Mat(c.R), om);
  j["om"] = {om.at<double>(0), om.at<double>(1), om.at<double>(2)};
  j["rectified"] = {{"f", c.f()}, {"cx", c.cx()}, {"cy", c.cy()}, {"baseline_m", c.baseline()}};
  j["ms"] = ms;
  return j;
}

StereoCalibrationResult CalibrateStereo(const std::vector<cv::Mat>& left_images,
                                        const std::vector<cv::Mat>& right_images,
                                        const std::vector<std::string>& names,
                                        const StereoCalibrationOptions& options) {
  options.Check();
  const auto t0 = std::chrono::steady_clock::now();
  if (left_images.size() != right_images.size())
    throw InputError("", "RIGHT_GLOB", "as many right images as left images (" + std::to_string(left_images.size()) +
                                           "), got " + std::to_string(right_images.size()));
  StereoCalibrationResult res;
  res.pairs.resize(left_images.size());
  cv::Size size;
  std::vector<Corners> left, right;
  std::vector<size_t> index;  // pair index of each detected board
  for (size_t i = 0; i < left_images.size(); ++i) {
    CalibrationPair& p = res.pairs[i];
    p.left = p.right = i < names.size() ? names[i] : "pair " + std::to_string(i);
    const cv::Mat& l = left_images[i];
    const cv::Mat& r = right_images[i];
    if (l.empty() || r.empty()) {
      p.reason = std::string(l.empty() ? "left" : "right") + " image unreadable";
      continue;
    }
    if (l.size() != r.size()) {
      p.reason = "left and right image sizes differ";
      continue;
    }
    if (size.area() == 0) size = l.size();
    if (l.size() != size) {
      p.reason = "image size differs from the first pair's";
      continue;
    }
    Corners cl, cr;
    const bool fl = FindCorners(ToGray(l), options, &cl);
    const bool fr = FindCorners(ToGray(r), options, &cr);
    if (!fl || !fr) {
      p.reason = std::string("chessboard ") + std::to_string(options.board.width) + "x" +
                 std::to_string(options.board.height) + " not found in the " +
                 (!fl && !fr ? "left and right images" : !fl ? "left image" : "right image");
      continue;
    }
    left.push_back(cl);
    right.push_back(cr);
    index.push_back(i);
  }
  auto need_three = [&]() {
    if (left.size() < 3)
      throw InputError("", "LEFT_GLOB/RIGHT_GLOB",
                       "at least 3 pairs showing the board in both views, got " + std::to_string(left.size()));
  };
  need_three();

  JointFit fit = Fit(left, right, size, options);
  // One round of outlier rejection: drop pairs whose own reprojection RMS (the mean
  // square over both views) exceeds the limit, and refit.
  auto pair_rms = [&](int k) {
    const double a = fit.per_view.at<double>(k, 0), b = fit.per_view.at<double>(k, 1);
    return std::sqrt(0.5 * (a * a + b * b));
  };
  std::vector<Corners> keep_l, keep_r;
  std::vector<size_t> keep_i;
  for (size_t k = 0; k < index.size(); ++k) {
    const double e = pair_rms(static_cast<int>(k));
    res.pairs[index[k]].rms = e;
    if (e > options.max_pair_rms) {
      char buf[128];
      std::snprintf(buf, sizeof buf, "reprojection RMS %.3f px > %.3f px", e, options.max_pair_rms);
      res.pairs[index[k]].reason = buf;
    } else {
      keep_l.push_back(left[k]);
      keep_r.push_back(right[k]);
      keep_i.push_back(index[k]);
    }
  }
  if (keep_i.size() != index.size()) {
    left.swap(keep_l);
    right.swap(keep_r);
    index.swap(keep_i);
    need_three();
    fit = Fit(left, right, size, options);
    for (size_t k = 0; k < index.size(); ++k) res.pairs[index[k]].rms = pair_rms(static_cast<int>(k));
  }
  for (size_t i : index) res.pairs[i].used = true;
  res.pairs_used = static_cast<int>(index.size());
  res.rms = fit.rms;
  res.rms_left = fit.rms_left;
  res.rms_right = fit.rms_right;

  // Rectification: both views rotated to a common plane, principal points equal
  // (CALIB_ZERO_DISPARITY: doffs = 0), as the contract's rectified pairs.
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(fit.K1, fit.D1, fit.K2, fit.D2, size, fit.R, fit.T, R1, R2, P1, P2, Q,
                    cv::CALIB_ZERO_DISPARITY, options.alpha, size);
  StereoCalib& c = res.calib;
  c.image_width = size.width;
  c.image_height = size.height;
  c.K1 = cv::Matx33d(fit.K1);
  c.K2 = cv::Matx33d(fit.K2);
  c.D1 = fit.D1.reshape(1, 1).clone();
  c.D2 = fit.D2.reshape(1, 1).clone();
  c.R = cv::Matx33d(fit.R);
  c.T = cv::Vec3d(fit.T.at<double>(0), fit.T.at<double>(1), fit.T.at<double>(2));
  c.R1 = cv::Matx33d(R1);
  c.R2 = cv::Matx33d(R2);
  c.P1 = cv::Matx34d(P1);
  c.P2 = cv::Matx34d(P2);
  c.Q = cv::Matx44d(Q);
  res.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

StereoCalibrationResult CalibrateStereo(const std::vector<std::string>& left_paths,
                                        const std::vector<std::string>& right_paths,
                                        const StereoCalibrationOptions& options) {
  if (left_paths.size() != right_paths.size())
    throw InputError("", "RIGHT_GLOB", "as many right images as left images (" + std::to_string(left_paths.size()) +
                                           "), got " + std::to_string(right_paths.size()));
  std::vector<cv::Mat> l, r;
  std::vector<std::string> names;
  for (size_t i = 0; i < left_paths.size(); ++i) {
    l.push_back(TryReadImage(left_paths[i], cv::IMREAD_GRAYSCALE));
    r.push_back(TryReadImage(right_paths[i], cv::IMREAD_GRAYSCALE));
    names.push_back(left_paths[i]);
  }
  StereoCalibrationResult res = CalibrateStereo(l, r, names, options);
  for (size_t i = 0; i < res.pairs.size(); ++i) {
    res.pairs[i].left = left_paths[i];
    res.pairs[i].right = right_paths[i];
  }
  return res;
}

}  // namespace stepover
