#include "pipeline/paper/height_from_disparity.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/stage_timer.h"
#include "core/stats.h"

namespace stepover::pipeline {

void HeightOptions::Check() const {
  STEPOVER_CHECK_GE(edge_offset, 0);
  STEPOVER_CHECK_GE(edge_band, 1);
  STEPOVER_CHECK_GE(column_margin, 0);
  STEPOVER_CHECK_GE(trim_fraction, 0);
  STEPOVER_CHECK_LT(trim_fraction, 0.5);
  STEPOVER_CHECK_GE(min_points, 1);
}

nlohmann::json HeightResult::Figures() const {
  return {{"height", height},       {"camera_height", camera_height}, {"spread_mad", spread},
          {"top_edge_points", points}, {"median_dP", median_dP},     {"median_dF", median_dF}};
}

double FloorDisparity(const StereoCalib& calib, double u, double v) {
  STEPOVER_CHECK(calib.floor_plane.has_value());
  const cv::Vec4d& p = *calib.floor_plane;
  const double rx = (u - calib.cx()) / calib.f(), ry = (v - calib.cy()) / calib.P1(1, 1);
  const double nr = p[0] * rx + p[1] * ry + p[2];
  if (nr >= 0 || p[3] <= 0) return 0.0;
  return -(calib.f() * calib.baseline() / p[3]) * nr - calib.doffs();
}

HeightResult EstimateHeight(const cv::Mat& mask, const cv::Mat& disparity, const StereoCalib& calib,
                            const HeightOptions& o) {
  o.Check();
  StageTimer timer;
  HeightResult out;
  if (!calib.floor_plane) {
    out.reason = "height: calib.yml has no floor_plane, and eqs. 5-8 need the floor's disparity";
    out.ms = timer.ms();
    return out;
  }
  out.camera_height = calib.camera_height ? *calib.camera_height : (*calib.floor_plane)[3];
  const cv::Rect bb = cv::boundingRect(mask);
  std::vector<double> dps, dfs;
  for (int x = bb.x + o.column_margin; x < bb.x + bb.width - o.column_margin; ++x) {
    int top = -1;
    for (int y = bb.y; y < bb.y + bb.height; ++y)
      if (mask.at<uchar>(y, x)) {
        top = y;
        break;
      }
    if (top < 0) continue;
    for (int y = top + o.edge_offset; y < std::min(bb.y + bb.height, top + o.edge_offset + o.edge_band); ++y) {
      if (!mask.at<uchar>(y, x)) break;
      const float d = disparity.at<float>(y, x);
      if (!std::isfinite(d)) continue;
      // Eq. 8 with the disparities measured from the principal points' offset (d + doffs).
      const double dP = d + calib.doffs();
      const double dF = FloorDisparity(calib, x, y) + calib.doffs();
      if (dP <= 0 || dF <= 0) break;
      out.edge_pixels.emplace_back(static_cast<float>(x), static_cast<float>(y));
      out.heights.push_back(out.camera_height * (1.0 - dF / dP));
      dps.push_back(dP);
      dfs.push_back(dF);
      break;
    }
  }
  out.points = static_cast<int>(out.heights.size());
  if (out.points < o.min_points) {
    out.reason = "height: only " + std::to_string(out.points) + " top-edge points with a disparity (need " +
                 std::to_string(o.min_points) + ")";
    out.ms = timer.ms();
    return out;
  }
  const double med = Median(out.heights);
  if (o.aggregate == HeightOptions::Aggregate::kMedian) {
    out.height = med;
  } else {
    std::vector<double> s = out.heights;
    std::sort(s.begin(), s.end());
    const size_t k = static_cast<size_t>(o.trim_fraction * s.size());
    double sum = 0;
    for (size_t i = k; i < s.size() - k; ++i) sum += s[i];
    out.height = sum / static_cast<double>(s.size() - 2 * k);
  }
  std::vector<double> dev;
  for (double h : out.heights) dev.push_back(std::abs(h - med));
  out.spread = Median(dev);
  out.median_dP = Median(dps);
  out.median_dF = Median(dfs);
  out.ok = std::isfinite(out.height) && out.height > 0;
  if (!out.ok) out.reason = "height: the top edge is not above the floor (PH <= 0)";
  out.ms = timer.ms();
  return out;
}

}  // namespace stepover::pipeline
