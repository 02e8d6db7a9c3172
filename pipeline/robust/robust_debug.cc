#include "pipeline/robust/robust_debug.h"

#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/image_io.h"
#include "pipeline/debug_output.h"

namespace stepover::pipeline {

namespace {
// Edges of Box::Corners(): bottom ring, top ring, verticals.
const int kEdges[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6},
                           {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
}  // namespace

std::array<Eigen::Vector3d, 8> BoxCornersInCamera(const Box& box, const FloorFrame& frame) {
  auto c = box.Corners();
  for (auto& p : c) p = frame.ToCamera(p);
  return c;
}

void DrawBox(cv::Mat* image, const Box& box, const FloorFrame& frame, const StereoCalib& calib,
             const cv::Scalar& bgr, int thickness) {
  const auto c = BoxCornersInCamera(box, frame);
  cv::Point2d px[8];
  bool ok[8];
  for (int k = 0; k < 8; ++k) {
    ok[k] = c[k].z() > 1e-6;
    if (ok[k]) px[k] = {calib.f() * c[k].x() / c[k].z() + calib.cx(), calib.P1(1, 1) * c[k].y() / c[k].z() + calib.cy()};
  }
  // Sub-pixel line positions (shift 4 = 1/16 px).
  for (const auto& e : kEdges)
    if (ok[e[0]] && ok[e[1]])
      cv::line(*image, cv::Point(cvRound(px[e[0]].x * 16), cvRound(px[e[0]].y * 16)),
               cv::Point(cvRound(px[e[1]].x * 16), cvRound(px[e[1]].y * 16)), bgr, thickness, cv::LINE_AA, 4);
}

void WriteRobustDebug(const std::string& dir, const StereoInput& input, const Measurement& m,
                      const RobustDetails& d) {
  namespace fs = std::filesystem;
  MakeDirs(dir);
  cv::Mat vis = input.left.clone();
  cv::rectangle(vis, d.roi, cv::Scalar(255, 128, 0), 1);
  if (d.box.ok) {
    DrawBox(&vis, d.box.initial, d.frame, input.calib, cv::Scalar(0, 255, 255), 1);
    DrawBox(&vis, d.box.box, d.frame, input.calib, cv::Scalar(0, 255, 0), 1);
  }
  const std::string label = m.obstacles.empty()
                                ? "robust: " + m.reason
                                : cv::format("robust: L %.1f W %.1f H %.1f mm", 1000 * m.obstacles[0].length,
                                             1000 * m.obstacles[0].width, 1000 * m.obstacles[0].height);
  cv::putText(vis, label, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(vis, label, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  WriteImageAtomic((fs::path(dir) / kDebugOverlay).string(), vis);

  if (!d.sgbm.disparity.empty()) WriteDisparityDebug(dir, m.disparity.empty() ? d.sgbm.disparity : m.disparity);

  std::vector<Eigen::Vector3d> box_pts;
  std::vector<std::pair<int, int>> edges;
  if (d.box.ok) {
    for (const auto& p : BoxCornersInCamera(d.box.box, d.frame)) box_pts.push_back(p);
    for (const auto& e : kEdges) edges.emplace_back(e[0], e[1]);
  }
  WritePly((fs::path(dir) / kDebugCloud).string(),
           std::string("stepover robust method: cloud (left camera frame, m)") + (box_pts.empty() ? "" : " + fitted box"),
           d.cloud.cloud.xyz, d.cloud.cloud.bgr, box_pts, edges);
}

}  // namespace stepover::pipeline
