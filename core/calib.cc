#include "core/calib.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace stepover {

bool StereoCalib::IsRectified(double tol) const {
  auto is_eye = [&](const cv::Matx33d& m) { return cv::norm(m - cv::Matx33d::eye(), cv::NORM_INF) <= tol; };
  auto zero = [&](const cv::Mat& d) { return d.empty() || cv::norm(d, cv::NORM_INF) <= tol; };
  return is_eye(R1) && is_eye(R2) && zero(D1) && zero(D2);
}

StereoCalib MakeParallelRig(int width, int height, double fx, double fy, double cx, double cy, double baseline) {
  StereoCalib c;
  c.image_width = width;
  c.image_height = height;
  c.K1 = cv::Matx33d(fx, 0, cx, 0, fy, cy, 0, 0, 1);
  c.K2 = c.K1;
  c.R = cv::Matx33d::eye();
  c.T = cv::Vec3d(-baseline, 0, 0);
  c.R1 = c.R2 = cv::Matx33d::eye();
  c.P1 = cv::Matx34d(fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0);
  c.P2 = cv::Matx34d(fx, 0, cx, -fx * baseline, 0, fy, cy, 0, 0, 0, 1, 0);
  // As cv::stereoRectify: Q = [1 0 0 -cx; 0 1 0 -cy; 0 0 0 f; 0 0 -1/Tx (cx - cx')/Tx], Tx = -B.
  c.Q = cv::Matx44d(1, 0, 0, -cx, 0, 1, 0, -cy, 0, 0, 0, fx, 0, 0, 1.0 / baseline, 0);
  return c;
}

namespace {
template <typename M>
M ReadMat(const cv::FileStorage& fs, const std::string& path, const char* key, int rows, int cols) {
  cv::FileNode n = fs[key];
  if (n.empty()) throw InputError(path, key, "a " + std::to_string(rows) + "x" + std::to_string(cols) + " matrix");
  cv::Mat m;
  n >> m;
  if (m.empty() || m.total() != static_cast<size_t>(rows * cols))
    throw InputError(path, key, "a " + std::to_string(rows) + "x" + std::to_string(cols) + " matrix");
  m.convertTo(m, CV_64F);
  return M(m.reshape(1, rows));
}

cv::Mat ReadDist(const cv::FileStorage& fs, const std::string& path, const char* key) {
  cv::FileNode n = fs[key];
  if (n.empty()) throw InputError(path, key, "a distortion vector (1xN, N in 4,5,8,12,14)");
  cv::Mat m;
  n >> m;
  const size_t k = m.total();
  if (!(k == 0 || k == 4 || k == 5 || k == 8 || k == 12 || k == 14))
    throw InputError(path, key, "a distortion vector (1xN, N in 4,5,8,12,14)");
  m.convertTo(m, CV_64F);
  return k == 0 ? cv::Mat::zeros(1, 5, CV_64F) : m.reshape(1, 1).clone();
}

int ReadInt(const cv::FileStorage& fs, const std::string& path, const char* key) {
  cv::FileNode n = fs[key];
  if (n.empty() || !n.isInt() || static_cast<int>(n) <= 0) throw InputError(path, key, "a positive integer");
  return static_cast<int>(n);
}
}  // namespace

StereoCalib ReadCalibYml(const std::string& path) {
  if (!std::filesystem::exists(path)) throw InputError(path, "", "a calibration file (calib.yml)");
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) throw InputError(path, "", "an OpenCV FileStorage YAML file");
  } catch (const cv::Exception& e) {
    throw InputError(path, "", "an OpenCV FileStorage YAML file (" + e.msg + ")");
  }
  StereoCalib c;
  c.image_width = ReadInt(fs, path, "image_width");
  c.image_height = ReadInt(fs, path, "image_height");
  c.K1 = ReadMat<cv::Matx33d>(fs, path, "K1", 3, 3);
  c.K2 = ReadMat<cv::Matx33d>(fs, path, "K2", 3, 3);
  c.D1 = ReadDist(fs, path, "D1");
  c.D2 = ReadDist(fs, path, "D2");
  c.R = ReadMat<cv::Matx33d>(fs, path, "R", 3, 3);
  c.T = cv::Vec3d(ReadMat<cv::Matx31d>(fs, path, "T", 3, 1).val);
  c.R1 = ReadMat<cv::Matx33d>(fs, path, "R1", 3, 3);
  c.R2 = ReadMat<cv::Matx33d>(fs, path, "R2", 3, 3);
  c.P1 = ReadMat<cv::Matx34d>(fs, path, "P1", 3, 4);
  c.P2 = ReadMat<cv::Matx34d>(fs, path, "P2", 3, 4);
  c.Q = ReadMat<cv::Matx44d>(fs, path, "Q", 4, 4);
  if (c.P1(0, 0) <= 0) throw InputError(path, "P1", "a positive focal length P1(0,0)");
  if (c.baseline() <= 0) throw InputError(path, "P2", "P2(0,3) = -f * baseline with baseline > 0 (right camera on +x)");
  if (!fs["camera_height"].empty()) {
    const cv::FileNode n = fs["camera_height"];
    if (!n.isReal() && !n.isInt()) throw InputError(path, "camera_height", "a number (metres)");
    c.camera_height = static_cast<double>(n);
  }
  if (!fs["floor_plane"].empty()) c.floor_plane = cv::Vec4d(ReadMat<cv::Matx14d>(fs, path, "floor_plane", 1, 4).val);
  // The belief's 1-sigma, where calib.yml states it.
  const std::pair<const char*, std::optional<double>*> sigmas[] = {
      {"camera_height_sigma", &c.camera_height_sigma}, {"pitch_sigma", &c.pitch_sigma}, {"roll_sigma", &c.roll_sigma},
      {"focal_sigma_rel", &c.focal_sigma_rel}, {"baseline_sigma_rel", &c.baseline_sigma_rel}};
  for (const auto& [key, field] : sigmas) {
    const cv::FileNode n = fs[key];
    if (n.empty()) continue;
    const double v = (n.isReal() || n.isInt()) ? static_cast<double>(n) : -1.0;
    if (!std::isfinite(v) || v < 0) throw InputError(path, key, "a non-negative number (the belief's 1-sigma)");
    *field = v;
  }
  return c;
}

void WriteCalibYml(const std::string& path, const StereoCalib& c) {
  WriteFileAtomicVia(path, [&](const std::string& tmp) {
    cv::FileStorage fs(tmp, cv::FileStorage::WRITE);
    if (!fs.isOpened()) throw std::runtime_error("cannot write " + tmp);
    fs << "image_width" << c.image_width << "image_height" << c.image_height;
    fs << "K1" << cv::Mat(c.K1) << "D1" << c.D1 << "K2" << cv::Mat(c.K2) << "D2" << c.D2;
    fs << "R" << cv::Mat(c.R) << "T" << cv::Mat(c.T);
    fs << "R1" << cv::Mat(c.R1) << "R2" << cv::Mat(c.R2) << "P1" << cv::Mat(c.P1) << "P2" << cv::Mat(c.P2);
    fs << "Q" << cv::Mat(c.Q);
    if (c.camera_height) fs << "camera_height" << *c.camera_height;
    if (c.floor_plane) fs << "floor_plane" << cv::Mat(cv::Matx14d(c.floor_plane->val));
    if (c.camera_height_sigma) fs << "camera_height_sigma" << *c.camera_height_sigma;
    if (c.pitch_sigma) fs << "pitch_sigma" << *c.pitch_sigma;
    if (c.roll_sigma) fs << "roll_sigma" << *c.roll_sigma;
    if (c.focal_sigma_rel) fs << "focal_sigma_rel" << *c.focal_sigma_rel;
    if (c.baseline_sigma_rel) fs << "baseline_sigma_rel" << *c.baseline_sigma_rel;
    fs.release();
  });
}

void WriteCalibTxt(const std::string& path, const StereoCalib& c, int ndisp) {
  auto k = [](const cv::Matx34d& P) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "[%.6f 0 %.6f; 0 %.6f %.6f; 0 0 1]", P(0, 0), P(0, 2), P(1, 1), P(1, 2));
    return std::string(buf);
  };
  std::ostringstream o;
  o.precision(10);
  o << "cam0=" << k(c.P1) << "\n"
    << "cam1=" << k(c.P2) << "\n"
    << "doffs=" << c.doffs() << "\n"
    << "baseline=" << c.baseline() * 1000.0 << "\n"
    << "width=" << c.image_width << "\n"
    << "height=" << c.image_height << "\n"
    << "ndisp=" << ndisp << "\n";
  WriteFileAtomic(path, o.str());
}

}  // namespace stepover
