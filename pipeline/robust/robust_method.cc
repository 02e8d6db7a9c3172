#include "pipeline/robust/robust_method.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/stage_timer.h"
#include "core/stats.h"

namespace stepover::pipeline {

void RobustOptions::Check() const {
  if (use_segmentation) segmentation.Check();
  STEPOVER_CHECK(roi_margin_frac >= 0 && roi_margin_px >= 0);
  STEPOVER_CHECK(unsegmented_min_points >= 1 && unsegmented_min_height >= 0);
  STEPOVER_CHECK(roi_min_width_frac >= 0 && roi_min_width_frac <= 1);
  STEPOVER_CHECK(mask_dilate_px >= 0 && ring_inner_px >= 0 && ring_outer_px > ring_inner_px);
  STEPOVER_CHECK(matcher == "sgbm" || matcher == "region_growing");
  sgbm.Check();
  if (matcher == "region_growing") growing.Check();
  STEPOVER_CHECK(growing_seed_step >= 1);
  refine.Check();
  cloud.Check();
  floor.Check();
  cluster.Check();
  box.Check();
  STEPOVER_CHECK(decision_sigmas >= 0);
}

namespace {

bool AllFinite(std::initializer_list<double> v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

// Pixels of the obstacle: its points projected into the left image, closed.
cv::Mat ObstacleMask(const std::vector<Eigen::Vector3d>& pts_floor, const FloorFrame& frame,
                     const StereoCalib& calib, cv::Size size) {
  cv::Mat m(size, CV_8U, cv::Scalar(0));
  for (const auto& q : pts_floor) {
    const Eigen::Vector3d x = frame.ToCamera(q);
    if (x.z() <= 0) continue;
    const int u = static_cast<int>(std::lround(calib.f() * x.x() / x.z() + calib.cx()));
    const int v = static_cast<int>(std::lround(calib.P1(1, 1) * x.y() / x.z() + calib.cy()));
    if (u >= 0 && v >= 0 && u < size.width && v < size.height) m.at<uchar>(v, u) = 255;
  }
  cv::morphologyEx(m, m, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(7, 7)));
  return m;
}

}  // namespace

namespace {
Measurement MeasureOnce(const StereoInput& input, const RobustOptions& options, RobustDetails* details);
}  // namespace

Measurement MeasureRobust(const StereoInput& input, const RobustOptions& options, RobustDetails* details) {
  options.Check();
  Measurement m = MeasureOnce(input, options, details);
  if (m.obstacles.empty() && options.unrefined_fallback && options.sgbm.refine_radius > 0 &&
      options.precomputed_disparity.empty()) {
    RobustOptions o = options;
    o.sgbm.refine_radius = 0;
    Measurement again = MeasureOnce(input, o, details);
    if (!again.obstacles.empty()) {
      again.total_ms += m.total_ms;
      again.stages.insert(again.stages.begin(),
                          {"refined_attempt", m.total_ms, {{"reason", m.reason}, {"fallback", "unrefined SGBM"}}});
      return again;
    }
  }
  return m;
}

namespace {
Measurement MeasureOnce(const StereoInput& input, const RobustOptions& options, RobustDetails* details) {
  StageTimer total;
  RobustDetails local;
  RobustDetails& d = details ? *details : local;
  Measurement m;
  m.method = "robust";
  const StereoCalib& calib = input.calib;
  const cv::Size size = input.left.size();
  auto finish = [&](const std::string& reason) {
    m.reason = reason;
    m.total_ms = total.ms();
    return m;
  };

  // Region of interest: the segmented obstacle and the floor around it.
  {
    StageTimer t;
    cv::Rect roi(0, 0, size.width, size.height);
    nlohmann::json fig;
    if (options.use_segmentation) {
      d.segmentation = SegmentObstacle(input.left, options.segmentation, &calib);
      fig["segmentation"] = d.segmentation.Figures();
      if (d.segmentation.found && d.segmentation.bbox.area() > 0) {
        const cv::Rect b = d.segmentation.bbox;
        const int mx = std::max(options.roi_margin_px, static_cast<int>(options.roi_margin_frac * b.width));
        const int my = std::max(options.roi_margin_px, static_cast<int>(options.roi_margin_frac * b.height));
        int x0 = b.x - mx, x1 = b.x + b.width + mx, y0 = b.y - my, y1 = b.y + b.height + my;
        if (options.roi_to_bottom) y1 = size.height;
        const int min_w = static_cast<int>(options.roi_min_width_frac * size.width);
        if (x1 - x0 < min_w) {
          const int grow = (min_w - (x1 - x0) + 1) / 2;
          x0 -= grow, x1 += grow;
        }
        roi = cv::Rect(x0, y0, x1 - x0, y1 - y0) & cv::Rect(0, 0, size.width, size.height);
      }
    }
    d.roi = roi;
    fig["from"] = roi.area() == size.area() ? "full_image" : "segmentation";
    fig["roi"] = {roi.x, roi.y, roi.width, roi.height};
    m.stages.push_back({"roi", t.ms(), fig});
  }

  // Dense disparity over the ROI.
  cv::Mat roi_mask(size, CV_8U, cv::Scalar(0));
  roi_mask(d.roi).setTo(255);
  if (options.precomputed_disparity.empty()) {
    d.sgbm = ComputeSgbmDisparity(input.left, input.right, roi_mask, options.sgbm);
    m.stages.push_back({"sgbm", d.sgbm.ms, d.sgbm.Figures()});
  }
  cv::Mat disparity = d.sgbm.disparity;
  if (!options.precomputed_disparity.empty()) {
    STEPOVER_CHECK(options.precomputed_disparity.type() == CV_32F && options.precomputed_disparity.size() == size);
    disparity = cv::Mat(size, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
    options.precomputed_disparity(d.roi).copyTo(disparity(d.roi));
  } else if (options.matcher == "region_growing") {
    // The paper's matcher, seeded from the consistent SGBM disparities on a grid.
    std::vector<DenseSeed> seeds;
    for (int y = d.roi.y; y < d.roi.y + d.roi.height; y += options.growing_seed_step)
      for (int x = d.roi.x; x < d.roi.x + d.roi.width; x += options.growing_seed_step) {
        const float v = disparity.at<float>(y, x);
        if (std::isfinite(v)) seeds.push_back({cv::Point2f(float(x), float(y)), v});
      }
    DenseDisparity grown = GrowRegions(input.left, input.right, roi_mask, seeds, options.growing);
    m.stages.push_back({"region_growing", grown.ms, grown.Figures()});
    disparity = grown.disparity;
  }
  m.disparity = disparity;

  // Points, optionally refined, then filtered.
  StageTimer tp;
  RawPoints raw = PointsFromDisparity(disparity, input.left, calib, options.cloud);
  const double raw_ms = tp.ms();
  if (options.refine_triangulation) {
    d.refine = RefineTriangulation(&raw, calib, options.refine);
    m.stages.push_back({"refine_triangulation", d.refine.ms, d.refine.Figures()});
  }
  d.cloud = BuildPointCloud(raw, options.cloud);
  d.cloud.ms += raw_ms;
  m.stages.push_back({"point_cloud", d.cloud.ms, d.cloud.Figures()});

  // Floor from the images.
  d.floor = FitFloor(d.cloud.cloud, calib, options.floor);
  nlohmann::json floor_fig = d.floor.Figures();
  Plane floor_plane = d.floor.plane;
  if (!d.floor.ok) {
    if (options.calib_floor_fallback && calib.floor_plane) {
      const cv::Vec4d& fp = *calib.floor_plane;
      floor_plane.n = Eigen::Vector3d(fp[0], fp[1], fp[2]).normalized();
      floor_plane.d = fp[3];
      d.floor_from_calib = true;
    } else {
      m.stages.push_back({"floor_fit", d.floor.ms, floor_fig});
      return finish("floor_fit: " + d.floor.reason);
    }
  }
  floor_fig["source"] = d.floor_from_calib ? "calib" : "fitted";
  m.stages.push_back({"floor_fit", d.floor.ms, floor_fig});
  d.frame = MakeFloorFrame(floor_plane);

  // The obstacle cluster, among the points the segmentation allows.
  const bool gated = options.use_segmentation && d.segmentation.found;
  const Cloud* candidates = &d.cloud.cloud;
  if (gated) {
    cv::Mat gate = d.segmentation.mask.clone();
    if (options.mask_dilate_px > 0) {
      const int k = 2 * options.mask_dilate_px + 1;
      cv::dilate(gate, gate, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
    }
    d.obstacle_gate = gate;
    RawPoints inside;
    for (size_t i = 0; i < raw.size(); ++i) {
      const int u = static_cast<int>(raw.uvd[i][0]), v = static_cast<int>(raw.uvd[i][1]);
      if (!gate.at<uchar>(v, u)) continue;
      inside.xyz.push_back(raw.xyz[i]);
      inside.uvd.push_back(raw.uvd[i]);
      inside.bgr.push_back(raw.bgr[i]);
    }
    d.obstacle_cloud = BuildPointCloud(inside, options.cloud);
    candidates = &d.obstacle_cloud.cloud;
  }
  ObstacleClusterOptions co = options.cluster;
  co.merge_all = co.merge_all || gated;  // the mask already chose one obstacle
  const bool unsegmented = options.use_segmentation && !d.segmentation.found;
  if (unsegmented) co.min_cluster_points = std::max(co.min_cluster_points, options.unsegmented_min_points);
  d.cluster = ClusterObstacle(*candidates, d.frame, co, calib.f() * calib.baseline());
  d.cluster.ms += d.obstacle_cloud.ms;
  if (gated) d.cluster.floor_points.clear();
  {
    nlohmann::json f = d.cluster.Figures();
    f["gated_by_mask"] = gated;
    if (gated) f["gated_cloud"] = d.obstacle_cloud.Figures();
    m.stages.push_back({"cluster", d.cluster.ms, f});
  }
  if (!d.cluster.found) return finish("cluster: " + d.cluster.reason);
  if (unsegmented) {
    std::vector<double> z;
    for (const auto& q : d.cluster.points) z.push_back(q.z());
    const double top = NthSmallestInPlace(&z, z.size() * 98 / 100);
    if (top < options.unsegmented_min_height)
      return finish("cluster: the segmentation found no obstacle (" + d.segmentation.reason +
                    ") and the highest cluster without it is " + cv::format("%.1f", 1000 * top) + " mm high (< " +
                    cv::format("%.0f", 1000 * options.unsegmented_min_height) + " mm)");
  }
  m.mask = ObstacleMask(d.cluster.points, d.frame, calib, size);

  // The box.
  BoxFitContext ctx;
  ctx.left_center = d.frame.FromCamera(Eigen::Vector3d::Zero());
  ctx.right_center = d.frame.FromCamera(Eigen::Vector3d(calib.baseline(), 0, 0));
  ctx.focal = calib.f();
  ctx.baseline = calib.baseline();
  std::vector<Eigen::Vector3d> ray_ends = d.cluster.floor_points;
  if (gated && options.silhouette) {
    // The mask's outline (pixel centres of its boundary pixels).
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(d.segmentation.mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    for (const auto& c : contours)
      for (const auto& q : c) ctx.silhouette.emplace_back(q.x, q.y);
    if (options.silhouette_right) {
      d.segmentation_right = SegmentRightFromLeft(input.right, d.segmentation, options.segmentation,
                                                  options.sgbm.min_disparity + options.sgbm.num_disparities);
      if (d.segmentation_right.found) {
        std::vector<std::vector<cv::Point>> rc;
        cv::findContours(d.segmentation_right.mask.clone(), rc, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
        for (const auto& c : rc)
          for (const auto& q : c) ctx.silhouette_right.emplace_back(q.x, q.y);
      }
    }
    ctx.cx_right = calib.cx_right();
    ctx.floor_to_camera_R = d.frame.R;
    ctx.floor_origin = d.frame.origin;
    ctx.fx = calib.f(), ctx.fy = calib.P1(1, 1), ctx.cx = calib.cx(), ctx.cy = calib.cy();
  } else if (gated) {
    // Silhouette rays: ring pixels just outside the mask, cast to the fitted floor.
    cv::Mat outer, inner;
    const int ko = 2 * options.ring_outer_px + 1, ki = 2 * options.ring_inner_px + 1;
    cv::dilate(d.segmentation.mask, outer, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(ko, ko)));
    cv::dilate(d.segmentation.mask, inner, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(ki, ki)));
    for (int v = 0; v < size.height; ++v)
      for (int u = 0; u < size.width; ++u) {
        if (!outer.at<uchar>(v, u) || inner.at<uchar>(v, u)) continue;
        const Eigen::Vector3d dir((u - calib.cx()) / calib.f(), (v - calib.cy()) / calib.P1(1, 1), 1.0);
        const double den = floor_plane.n.dot(dir);
        if (den >= -1e-9) continue;  // the ray does not come down to the floor
        const double t = -floor_plane.d / den;
        ray_ends.push_back(d.frame.FromCamera(t * dir));
      }
  }
  d.box = FitBox(d.cluster.points, ray_ends, ctx, options.box);
  m.stages.push_back({"box_fit", d.box.ms, d.box.Figures()});
  if (!d.box.ok) return finish("box_fit: " + d.box.reason);

  const Box& b = d.box.box;
  // The obstacle's region is now the fitted box's silhouette in the left image (the
  // convex hull of its projected corners), replacing the cluster points' footprint.
  {
    std::vector<cv::Point> px;
    bool in_front = true;
    for (const auto& c : b.Corners()) {
      const Eigen::Vector3d x = d.frame.ToCamera(c);
      if (x.z() <= 1e-6) in_front = false;
      else
        px.emplace_back(cvRound(calib.f() * x.x() / x.z() + calib.cx()),
                        cvRound(calib.P1(1, 1) * x.y() / x.z() + calib.cy()));
    }
    if (in_front) {
      std::vector<cv::Point> hull;
      cv::convexHull(px, hull);
      m.mask = cv::Mat::zeros(size, CV_8UC1);
      cv::fillConvexPoly(m.mask, hull, cv::Scalar(255));
    }
  }
  Obstacle o;
  o.length = b.length();
  o.width = b.width();
  o.height = b.height();
  const auto corners = b.Corners();
  double xmin = 1e300, xmax = -1e300;
  for (int k = 0; k < 4; ++k) {
    o.footprint_floor[k] = corners[k];
    xmin = std::min(xmin, corners[k].x());
    xmax = std::max(xmax, corners[k].x());
  }
  o.distance = xmin;
  o.extent_along_walk = xmax - xmin;
  if (!AllFinite({o.length, o.width, o.height, o.distance, o.extent_along_walk}))
    return finish("box_fit: the fit gave a non-finite value");
  if (d.box.covariance_ok && AllFinite({d.box.sigma_length, d.box.sigma_width, d.box.sigma_height})) {
    o.sigma_length = d.box.sigma_length;
    o.sigma_width = d.box.sigma_width;
    o.sigma_height = d.box.sigma_height;
  }
  {
    StageTimer t;
    const double k = options.decision_sigmas;
    const double margin_h = k * o.sigma_height.value_or(0.0);
    const double margin_x = k * std::max(o.sigma_length.value_or(0.0), o.sigma_width.value_or(0.0));
    o.decision = Decide(options.robot, o.height + margin_h, o.extent_along_walk + margin_x);
    m.stages.push_back({"decision", t.ms(),
                        {{"crossable", o.decision.crossable}, {"step_height", o.decision.step_height},
                         {"step_length", o.decision.step_length}, {"height_margin", margin_h},
                         {"extent_margin", margin_x}}});
  }
  m.obstacles.push_back(o);
  return finish("");
}
}  // namespace

}  // namespace stepover::pipeline
