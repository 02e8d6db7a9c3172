#include "pipeline/debug_output.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/image_io.h"

namespace stepover::pipeline {

cv::Mat DisparityColorMap(const cv::Mat& disparity) {
  cv::Mat out = cv::Mat::zeros(disparity.size(), CV_8UC3);
  if (disparity.empty()) return out;
  double lo = 1e300, hi = -1e300;
  for (int y = 0; y < disparity.rows; ++y)
    for (int x = 0; x < disparity.cols; ++x) {
      const float d = disparity.at<float>(y, x);
      if (std::isfinite(d)) lo = std::min(lo, static_cast<double>(d)), hi = std::max(hi, static_cast<double>(d));
    }
  if (lo > hi) return out;
  cv::Mat grey(disparity.size(), CV_8U, cv::Scalar(0)), valid(disparity.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < disparity.rows; ++y)
    for (int x = 0; x < disparity.cols; ++x) {
      const float d = disparity.at<float>(y, x);
      if (!std::isfinite(d)) continue;
      grey.at<uchar>(y, x) = static_cast<uchar>(std::lround(255.0 * (d - lo) / std::max(hi - lo, 1e-9)));
      valid.at<uchar>(y, x) = 255;
    }
  cv::Mat colour;
  cv::applyColorMap(grey, colour, cv::COLORMAP_TURBO);
  colour.copyTo(out, valid);
  return out;
}

void WriteDisparityDebug(const std::string& dir, const cv::Mat& disparity) {
  namespace fs = std::filesystem;
  MakeDirs(dir);
  WriteImageAtomic((fs::path(dir) / kDebugDisparityColor).string(), DisparityColorMap(disparity));
  WritePfm((fs::path(dir) / kDebugDisparity).string(), disparity);
}

void WritePly(const std::string& path, const std::string& comment, const std::vector<Eigen::Vector3d>& xyz,
              const std::vector<cv::Vec3b>& bgr, const std::vector<Eigen::Vector3d>& extra_points,
              const std::vector<std::pair<int, int>>& extra_edges, const cv::Vec3b& extra_bgr) {
  STEPOVER_CHECK_EQ(xyz.size(), bgr.size());
  std::ostringstream s;
  s << "ply\nformat ascii 1.0\ncomment " << comment << "\nelement vertex " << xyz.size() + extra_points.size()
    << "\nproperty float x\nproperty float y\nproperty float z\n"
    << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (!extra_edges.empty()) s << "element edge " << extra_edges.size() << "\nproperty int vertex1\nproperty int vertex2\n";
  s << "end_header\n";
  auto put = [&](const Eigen::Vector3d& p, const cv::Vec3b& c) {
    s << static_cast<float>(p.x()) << ' ' << static_cast<float>(p.y()) << ' ' << static_cast<float>(p.z()) << ' '
      << int(c[2]) << ' ' << int(c[1]) << ' ' << int(c[0]) << '\n';
  };
  for (size_t i = 0; i < xyz.size(); ++i) put(xyz[i], bgr[i]);
  for (const auto& p : extra_points) put(p, extra_bgr);
  const int base = static_cast<int>(xyz.size());
  for (const auto& [a, b] : extra_edges) s << base + a << ' ' << base + b << '\n';
  WriteFileAtomic(path, s.str());
}

}  // namespace stepover::pipeline
