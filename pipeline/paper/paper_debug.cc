#include "pipeline/paper/paper_debug.h"

#include <cmath>
#include <filesystem>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/image_io.h"

namespace stepover::pipeline {
namespace {

cv::Mat DrawMatches(const cv::Mat& left, const cv::Mat& right, const std::vector<SparseMatch>& matches,
                    const cv::Scalar& colour) {
  cv::Mat canvas;
  cv::hconcat(left, right, canvas);
  const float off = static_cast<float>(left.cols);
  for (const auto& m : matches) {
    const cv::Point2f a = m.left, b(m.right.x + off, m.right.y);
    cv::circle(canvas, a, 3, colour, 1, cv::LINE_AA);
    cv::circle(canvas, b, 3, colour, 1, cv::LINE_AA);
    cv::line(canvas, a, b, colour, 1, cv::LINE_AA);
  }
  return canvas;
}

}  // namespace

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

void WritePaperDebug(const std::string& dir, const StereoInput& in, const PaperDetails& D) {
  namespace fs = std::filesystem;
  MakeDirs(dir);
  auto path = [&](const char* name) { return (fs::path(dir) / name).string(); };

  // The mask overlaid on the left image, with its outline and the top-edge points.
  cv::Mat overlay = in.left.clone();
  if (!D.seg_left.mask.empty()) {
    cv::Mat tint(in.left.size(), CV_8UC3, cv::Scalar(0, 0, 255));
    cv::Mat blend;
    cv::addWeighted(in.left, 0.5, tint, 0.5, 0, blend);
    blend.copyTo(overlay, D.seg_left.mask);
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(D.seg_left.mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    cv::drawContours(overlay, contours, -1, cv::Scalar(0, 255, 0), 1);
  }
  cv::rectangle(overlay, D.seg_left.floor.patch, cv::Scalar(255, 128, 0), 1);
  for (const auto& p : D.height.edge_pixels) overlay.at<cv::Vec3b>(cv::Point(p)) = cv::Vec3b(0, 255, 255);
  WriteImageAtomic(path("mask_overlay.png"), overlay);
  if (!D.seg_left.segmented.empty()) WriteImageAtomic(path("segmented_left.png"), D.seg_left.segmented);
  if (!D.seg_right.segmented.empty()) WriteImageAtomic(path("segmented_right.png"), D.seg_right.segmented);

  WriteImageAtomic(path("matches_putative.png"), DrawMatches(in.left, in.right, D.sparse.putative, {0, 0, 255}));
  WriteImageAtomic(path("matches_ransac.png"), DrawMatches(in.left, in.right, D.sparse.inliers, {0, 255, 0}));

  if (!D.dense.disparity.empty()) {
    WriteImageAtomic(path("disparity_color.png"), DisparityColorMap(D.dense.disparity));
    WritePfm(path("disparity.pfm"), D.dense.disparity);
  }

  // ASCII PLY of the triangulated points.
  std::ostringstream ply;
  ply << "ply\nformat ascii 1.0\ncomment stepover paper method, left camera frame, metres\n"
      << "element vertex " << D.cloud.points.size() << "\n"
      << "property float x\nproperty float y\nproperty float z\n"
      << "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  for (size_t i = 0; i < D.cloud.points.size(); ++i) {
    const auto& p = D.cloud.points[i];
    const cv::Vec3b c = in.left.at<cv::Vec3b>(cv::Point(D.cloud.pixels[i]));
    ply << static_cast<float>(p.x()) << ' ' << static_cast<float>(p.y()) << ' ' << static_cast<float>(p.z()) << ' '
        << int(c[2]) << ' ' << int(c[1]) << ' ' << int(c[0]) << '\n';
  }
  WriteFileAtomic(path("cloud.ply"), ply.str());
}

}  // namespace stepover::pipeline
