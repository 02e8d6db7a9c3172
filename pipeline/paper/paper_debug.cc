#include "pipeline/paper/paper_debug.h"

#include <filesystem>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/image_io.h"
#include "pipeline/debug_output.h"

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
  WriteImageAtomic(path(kDebugOverlay), overlay);
  if (!D.seg_left.segmented.empty()) WriteImageAtomic(path("segmented_left.png"), D.seg_left.segmented);
  if (!D.seg_right.segmented.empty()) WriteImageAtomic(path("segmented_right.png"), D.seg_right.segmented);

  WriteImageAtomic(path("matches_putative.png"), DrawMatches(in.left, in.right, D.sparse.putative, {0, 0, 255}));
  WriteImageAtomic(path("matches_ransac.png"), DrawMatches(in.left, in.right, D.sparse.inliers, {0, 255, 0}));

  if (!D.dense.disparity.empty()) WriteDisparityDebug(dir, D.dense.disparity);

  std::vector<cv::Vec3b> colours;
  for (const auto& px : D.cloud.pixels) colours.push_back(in.left.at<cv::Vec3b>(cv::Point(px)));
  WritePly(path(kDebugCloud), "stepover paper method: triangulated points (left camera frame, m)", D.cloud.points,
           colours);
}

}  // namespace stepover::pipeline
