#include "pipeline/robust/obstacle_mask.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/stage_timer.h"
#include "core/stats.h"

namespace stepover::pipeline {

void ObstacleMaskOptions::Check() const {
  STEPOVER_CHECK_GT(min_height, 0.0);
  STEPOVER_CHECK_GE(height_sigmas, 0.0);
  STEPOVER_CHECK_GT(max_height, min_height);
  STEPOVER_CHECK_GE(open_px, 0);
  STEPOVER_CHECK_GE(min_area_px, 1);
  STEPOVER_CHECK_GE(min_region_height, 0.0);
  STEPOVER_CHECK_GT(path_half_width, 0.0);
  STEPOVER_CHECK_GT(max_distance, 0.0);
  STEPOVER_CHECK_GE(merge_px, 0);
}

nlohmann::json ObstacleMaskResult::Figures() const {
  nlohmann::json j = {{"found", found},           {"regions", regions},         {"in_path", in_path},
                      {"merged", merged},         {"region_pixels", region_pixels}, {"hull_pixels", hull_pixels},
                      {"top_height", top_height}, {"nearest_ahead", nearest_ahead}};
  if (!reason.empty()) j["reason"] = reason;
  return j;
}

namespace {

struct Region {
  int label = 0, area = 0;
  double nearest = std::numeric_limits<double>::infinity();
  double top = 0;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();  // floor frame X, Y
  bool candidate = false;
};

std::vector<cv::Point> HullOf(const cv::Mat& mask) {
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  std::vector<cv::Point> all, hull;
  for (const auto& c : contours) all.insert(all.end(), c.begin(), c.end());
  if (!all.empty()) cv::convexHull(all, hull);
  return hull;
}

}  // namespace

ObstacleMaskResult FindObstacleAboveFloor(const cv::Mat& disparity, const FloorModel& floor, double sigma_d_px,
                                          const ObstacleMaskOptions& options) {
  options.Check();
  STEPOVER_CHECK(disparity.type() == CV_32F);
  StageTimer timer;
  ObstacleMaskResult res;
  const int W = disparity.cols, H = disparity.rows;
  const double h = floor.CameraHeight();
  const FloorFrame frame = MakeFloorFrame(floor.ToPlane());
  res.height = cv::Mat(H, W, CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  res.above = cv::Mat::zeros(H, W, CV_8U);
  for (int v = 0; v < H; ++v) {
    const float* dp = disparity.ptr<float>(v);
    float* hp = res.height.ptr<float>(v);
    uchar* ap = res.above.ptr<uchar>(v);
    for (int u = 0; u < W; ++u) {
      const double d = dp[u];
      if (!std::isfinite(d) || d <= 0) continue;
      const double df = floor.Disparity(u, v);
      const double z = h * (1.0 - df / d);
      hp[u] = static_cast<float>(z);
      // The height's noise: the matcher's on d and the floor fit's on dF.
      const double sz = std::hypot(h * df / (d * d) * sigma_d_px, h / d * floor.DisparitySigma(u, v));
      if (z > std::max(options.min_height, options.height_sigmas * sz) && z < options.max_height) ap[u] = 255;
    }
  }
  cv::Mat above = res.above;
  if (options.open_px > 0) {
    const int k = 2 * options.open_px + 1;
    cv::morphologyEx(res.above, above, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)));
  }
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(above, labels, stats, centroids, 8, CV_32S);
  std::vector<Region> regions(n);
  std::vector<std::vector<double>> heights(n);
  for (int v = 0; v < H; ++v) {
    const int* lp = labels.ptr<int>(v);
    const float* dp = disparity.ptr<float>(v);
    const float* hp = res.height.ptr<float>(v);
    for (int u = 0; u < W; ++u) {
      const int l = lp[u];
      if (l <= 0 || stats.at<int>(l, cv::CC_STAT_AREA) < options.min_area_px) continue;
      Region& r = regions[l];
      const double Z = floor.fx_b / dp[u];
      const Eigen::Vector3d q = frame.FromCamera(Z * floor.Ray(u, v));
      r.nearest = std::min(r.nearest, q.x());
      r.centroid += q.head<2>();
      ++r.area;
      heights[l].push_back(hp[u]);
    }
  }
  int best = -1;
  for (int l = 1; l < n; ++l) {
    Region& r = regions[l];
    r.label = l;
    if (r.area < options.min_area_px) continue;
    ++res.regions;
    r.centroid /= r.area;
    r.top = QuantileNearest(heights[l], 0.95);
    r.candidate = r.top >= options.min_region_height && std::abs(r.centroid.y()) <= options.path_half_width &&
                  r.centroid.x() > 0 && r.nearest <= options.max_distance;
    if (!r.candidate) continue;
    ++res.in_path;
    if (best < 0 || r.nearest < regions[best].nearest) best = l;
  }
  if (best < 0) {
    res.reason = res.regions == 0 ? "nothing stands above the floor (no region of " + std::to_string(options.min_area_px) +
                                        "+ px higher than " + cv::format("%.0f", 1000 * options.min_height) + " mm)"
                                  : "no region above the floor in the walking path (" + std::to_string(res.regions) +
                                        " outside it or too low)";
    res.ms = timer.ms();
    return res;
  }
  // The chosen region, and the regions near its hull (faces split by a failed edge).
  std::vector<char> taken(n, 0);
  taken[best] = 1;
  auto mask_of_taken = [&] {
    cv::Mat m = cv::Mat::zeros(H, W, CV_8U);
    for (int v = 0; v < H; ++v) {
      const int* lp = labels.ptr<int>(v);
      uchar* mp = m.ptr<uchar>(v);
      for (int u = 0; u < W; ++u)
        if (lp[u] > 0 && taken[lp[u]]) mp[u] = 255;
    }
    return m;
  };
  res.region = mask_of_taken();
  std::vector<cv::Point> hull = HullOf(res.region);
  if (options.merge_px > 0) {
    cv::Mat near = cv::Mat::zeros(H, W, CV_8U);
    cv::fillConvexPoly(near, hull, cv::Scalar(255));
    const int k = 2 * options.merge_px + 1;
    cv::dilate(near, near, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
    for (int v = 0; v < H; ++v) {
      const int* lp = labels.ptr<int>(v);
      const uchar* np = near.ptr<uchar>(v);
      for (int u = 0; u < W; ++u) {
        const int l = lp[u];
        if (l > 0 && np[u] && !taken[l] && regions[l].area >= options.min_area_px &&
            regions[l].top >= options.min_region_height) {
          taken[l] = 1;
          ++res.merged;
        }
      }
    }
    if (res.merged) {
      res.region = mask_of_taken();
      hull = HullOf(res.region);
    }
  }
  res.hull = cv::Mat::zeros(H, W, CV_8U);
  cv::fillConvexPoly(res.hull, hull, cv::Scalar(255));
  res.hull_points = hull;
  res.region_pixels = cv::countNonZero(res.region);
  res.hull_pixels = cv::countNonZero(res.hull);
  std::vector<double> zs;
  double nearest = std::numeric_limits<double>::infinity();
  for (int l = 1; l < n; ++l)
    if (taken[l]) {
      zs.insert(zs.end(), heights[l].begin(), heights[l].end());
      nearest = std::min(nearest, regions[l].nearest);
    }
  res.top_height = QuantileNearest(zs, 0.95);
  res.nearest_ahead = nearest;
  res.found = true;
  res.ms = timer.ms();
  return res;
}

}  // namespace stepover::pipeline
