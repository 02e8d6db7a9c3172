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
  STEPOVER_CHECK_GE(roi_margin_frac, 0);
  STEPOVER_CHECK_GE(roi_margin_px, 0);
  STEPOVER_CHECK_GE(unsegmented_min_points, 1);
  STEPOVER_CHECK_GE(unsegmented_min_height, 0);
  STEPOVER_CHECK_GE(roi_min_width_frac, 0);
  STEPOVER_CHECK_LE(roi_min_width_frac, 1);
  STEPOVER_CHECK_GE(mask_dilate_px, 0);
  STEPOVER_CHECK_GE(ring_inner_px, 0);
  STEPOVER_CHECK_GT(ring_outer_px, ring_inner_px);
  STEPOVER_CHECK_MSG(matcher == "sgbm" || matcher == "region_growing", "matcher = \"" + matcher + "\"");
  sgbm.Check();
  if (matcher == "region_growing") growing.Check();
  STEPOVER_CHECK_GE(growing_seed_step, 1);
  refine.Check();
  cloud.Check();
  floor.Check();
  cluster.Check();
  box.Check();
  STEPOVER_CHECK_GE(decision_sigmas, 0);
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

// The pixel centres of a mask's outer boundary.
std::vector<Eigen::Vector2d> Outline(const cv::Mat& mask) {
  std::vector<Eigen::Vector2d> out;
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  for (const auto& c : contours)
    for (const auto& q : c) out.emplace_back(q.x, q.y);
  return out;
}

// Stage 1: the segmented obstacle's bounding box widened by the margins, down to the
// bottom row and to the least width; the whole image without a segmentation.
void RoiStage(const StereoInput& in, const RobustOptions& o, RobustDetails* D, Measurement* m) {
  StageTimer t;
  const cv::Size size = in.left.size();
  cv::Rect roi(0, 0, size.width, size.height);
  nlohmann::json fig;
  if (o.use_segmentation) {
    D->segmentation = SegmentObstacle(in.left, o.segmentation, &in.calib);
    fig["segmentation"] = D->segmentation.Figures();
    if (D->segmentation.found && D->segmentation.bbox.area() > 0) {
      const cv::Rect b = D->segmentation.bbox;
      const int mx = std::max(o.roi_margin_px, static_cast<int>(o.roi_margin_frac * b.width));
      const int my = std::max(o.roi_margin_px, static_cast<int>(o.roi_margin_frac * b.height));
      int x0 = b.x - mx, x1 = b.x + b.width + mx, y0 = b.y - my, y1 = b.y + b.height + my;
      if (o.roi_to_bottom) y1 = size.height;
      const int min_w = static_cast<int>(o.roi_min_width_frac * size.width);
      if (x1 - x0 < min_w) {
        const int grow = (min_w - (x1 - x0) + 1) / 2;
        x0 -= grow, x1 += grow;
      }
      roi = cv::Rect(x0, y0, x1 - x0, y1 - y0) & cv::Rect(0, 0, size.width, size.height);
    }
  }
  D->roi = roi;
  fig["from"] = roi.area() == size.area() ? "full_image" : "segmentation";
  fig["roi"] = {roi.x, roi.y, roi.width, roi.height};
  m->stages.push_back({"roi", t.ms(), fig});
}

// Stage 2: the disparity the points come from, over the ROI: SGBM's; with matcher
// "region_growing", the paper's matcher grown from SGBM's consistent disparities on a
// grid; or the precomputed map.
cv::Mat DisparityStage(const StereoInput& in, const RobustOptions& o, RobustDetails* D, Measurement* m) {
  const cv::Size size = in.left.size();
  cv::Mat roi_mask(size, CV_8U, cv::Scalar(0));
  roi_mask(D->roi).setTo(255);
  if (o.precomputed_disparity.empty()) {
    D->sgbm = ComputeSgbmDisparity(in.left, in.right, roi_mask, o.sgbm);
    m->stages.push_back({"sgbm", D->sgbm.ms, D->sgbm.Figures()});
  }
  cv::Mat disparity = D->sgbm.disparity;
  if (!o.precomputed_disparity.empty()) {
    STEPOVER_CHECK(o.precomputed_disparity.type() == CV_32F && o.precomputed_disparity.size() == size);
    disparity = cv::Mat(size, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
    o.precomputed_disparity(D->roi).copyTo(disparity(D->roi));
  } else if (o.matcher == "region_growing") {
    std::vector<DenseSeed> seeds;
    for (int y = D->roi.y; y < D->roi.y + D->roi.height; y += o.growing_seed_step)
      for (int x = D->roi.x; x < D->roi.x + D->roi.width; x += o.growing_seed_step) {
        const float v = disparity.at<float>(y, x);
        if (std::isfinite(v)) seeds.push_back({cv::Point2f(float(x), float(y)), v});
      }
    RegionGrowingResult grown = GrowRegions(in.left, in.right, roi_mask, seeds, o.growing);
    m->stages.push_back({"region_growing", grown.ms, grown.Figures()});
    disparity = grown.disparity;
  }
  return disparity;
}

// Stage 3: every disparity triangulated (optionally refined by Ceres), then VoxelGrid
// and outlier removal. Returns the unfiltered points (the cluster's gate picks from them).
RawPoints PointCloudStage(const StereoInput& in, const cv::Mat& disparity, const RobustOptions& o, RobustDetails* D,
                          Measurement* m) {
  StageTimer t;
  RawPoints raw = PointsFromDisparity(disparity, in.left, in.calib, o.cloud);
  const double raw_ms = t.ms();
  if (o.refine_triangulation) {
    D->refine = RefineTriangulation(&raw, in.calib, o.refine);
    m->stages.push_back({"refine_triangulation", D->refine.ms, D->refine.Figures()});
  }
  D->cloud = BuildPointCloud(raw, o.cloud);
  D->cloud.ms += raw_ms;
  m->stages.push_back({"point_cloud", D->cloud.ms, D->cloud.Figures()});
  return raw;
}

// Stage 4: the floor plane fitted to the cloud, or, when the fit is refused, calib.yml's
// (calib_floor_fallback). False when there is neither.
bool FloorStage(const StereoCalib& calib, const RobustOptions& o, RobustDetails* D, Measurement* m) {
  D->floor = FitFloor(D->cloud.cloud, calib, o.floor);
  nlohmann::json fig = D->floor.Figures();
  D->floor_plane = D->floor.plane;
  if (!D->floor.ok) {
    if (!o.calib_floor_fallback || !calib.floor_plane) {
      m->stages.push_back({"floor_fit", D->floor.ms, fig});
      return false;
    }
    const cv::Vec4d& fp = *calib.floor_plane;
    D->floor_plane.n = Eigen::Vector3d(fp[0], fp[1], fp[2]).normalized();
    D->floor_plane.d = fp[3];
    D->floor_from_calib = true;
  }
  fig["source"] = D->floor_from_calib ? "calib" : "fitted";
  m->stages.push_back({"floor_fit", D->floor.ms, fig});
  D->frame = MakeFloorFrame(D->floor_plane);
  return true;
}

// Stage 5: the obstacle's points above the floor, clustered; with a segmentation, only
// those inside its mask dilated by mask_dilate_px (and every cluster there is the
// obstacle's). Returns the reason when there is none ("" when found).
std::string ClusterStage(const StereoCalib& calib, const RawPoints& raw, bool gated, const RobustOptions& o,
                         RobustDetails* D, Measurement* m) {
  const Cloud* candidates = &D->cloud.cloud;
  if (gated) {
    cv::Mat gate = D->segmentation.mask.clone();
    if (o.mask_dilate_px > 0) {
      const int k = 2 * o.mask_dilate_px + 1;
      cv::dilate(gate, gate, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
    }
    D->obstacle_gate = gate;
    RawPoints inside;
    for (size_t i = 0; i < raw.size(); ++i) {
      const int u = static_cast<int>(raw.uvd[i][0]), v = static_cast<int>(raw.uvd[i][1]);
      if (!gate.at<uchar>(v, u)) continue;
      inside.xyz.push_back(raw.xyz[i]);
      inside.uvd.push_back(raw.uvd[i]);
      inside.bgr.push_back(raw.bgr[i]);
    }
    D->obstacle_cloud = BuildPointCloud(inside, o.cloud);
    candidates = &D->obstacle_cloud.cloud;
  }
  ObstacleClusterOptions co = o.cluster;
  co.merge_all = co.merge_all || gated;  // the mask already chose one obstacle
  const bool unsegmented = o.use_segmentation && !D->segmentation.found;
  if (unsegmented) co.min_cluster_points = std::max(co.min_cluster_points, o.unsegmented_min_points);
  D->cluster = ClusterObstacle(*candidates, D->frame, co, calib.f() * calib.baseline());
  D->cluster.ms += D->obstacle_cloud.ms;
  if (gated) D->cluster.floor_points.clear();
  nlohmann::json fig = D->cluster.Figures();
  fig["gated_by_mask"] = gated;
  if (gated) fig["gated_cloud"] = D->obstacle_cloud.Figures();
  m->stages.push_back({"cluster", D->cluster.ms, fig});
  if (!D->cluster.found) return "cluster: " + D->cluster.reason;
  if (unsegmented) {
    // Without a mask the disparity alone must show a clearer obstacle (unsegmented_min_height).
    std::vector<double> z;
    for (const auto& q : D->cluster.points) z.push_back(q.z());
    const double top = NthSmallestInPlace(&z, z.size() * 98 / 100);
    if (top < o.unsegmented_min_height)
      return "cluster: the segmentation found no obstacle (" + D->segmentation.reason +
             ") and the highest cluster without it is " + cv::format("%.1f", 1000 * top) + " mm high (< " +
             cv::format("%.0f", 1000 * o.unsegmented_min_height) + " mm)";
  }
  return "";
}

// Stage 6's evidence besides the points: with a segmentation, the mask's outline in
// both images (silhouette) or the rays through a ring of pixels just outside it, cast
// to the floor (free space); without one, the rays to the cluster's floor points.
BoxFitContext BoxFitEvidence(const StereoInput& in, bool gated, const RobustOptions& o, RobustDetails* D,
                             std::vector<Eigen::Vector3d>* ray_ends) {
  const StereoCalib& calib = in.calib;
  BoxFitContext ctx;
  ctx.left_center = D->frame.FromCamera(Eigen::Vector3d::Zero());
  ctx.right_center = D->frame.FromCamera(Eigen::Vector3d(calib.baseline(), 0, 0));
  ctx.focal = calib.f();
  ctx.baseline = calib.baseline();
  *ray_ends = D->cluster.floor_points;
  if (gated && o.silhouette) {
    ctx.silhouette = Outline(D->segmentation.mask);
    if (o.silhouette_right) {
      D->segmentation_right = SegmentRightFromLeft(in.right, D->segmentation, o.segmentation,
                                                   o.sgbm.min_disparity + o.sgbm.num_disparities);
      if (D->segmentation_right.found) ctx.silhouette_right = Outline(D->segmentation_right.mask);
    }
    ctx.cx_right = calib.cx_right();
    ctx.floor_to_camera_R = D->frame.R;
    ctx.floor_origin = D->frame.origin;
    ctx.fx = calib.f(), ctx.fy = calib.P1(1, 1), ctx.cx = calib.cx(), ctx.cy = calib.cy();
  } else if (gated) {
    cv::Mat outer, inner;
    const int ko = 2 * o.ring_outer_px + 1, ki = 2 * o.ring_inner_px + 1;
    cv::dilate(D->segmentation.mask, outer, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(ko, ko)));
    cv::dilate(D->segmentation.mask, inner, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(ki, ki)));
    const Plane& floor = D->floor_plane;
    for (int v = 0; v < outer.rows; ++v)
      for (int u = 0; u < outer.cols; ++u) {
        if (!outer.at<uchar>(v, u) || inner.at<uchar>(v, u)) continue;
        const Eigen::Vector3d dir((u - calib.cx()) / calib.f(), (v - calib.cy()) / calib.P1(1, 1), 1.0);
        const double den = floor.n.dot(dir);
        if (den >= -1e-9) continue;  // the ray does not come down to the floor
        const double t = -floor.d / den;
        ray_ends->push_back(D->frame.FromCamera(t * dir));
      }
  }
  return ctx;
}

// The fitted box's silhouette in the left image (the convex hull of its projected
// corners); empty when a corner lies behind the camera.
cv::Mat BoxMask(const Box& box, const FloorFrame& frame, const StereoCalib& calib, cv::Size size) {
  std::vector<cv::Point> px;
  for (const auto& c : box.Corners()) {
    const Eigen::Vector3d x = frame.ToCamera(c);
    if (x.z() <= 1e-6) return cv::Mat();
    px.emplace_back(cvRound(calib.f() * x.x() / x.z() + calib.cx()),
                    cvRound(calib.P1(1, 1) * x.y() / x.z() + calib.cy()));
  }
  std::vector<cv::Point> hull;
  cv::convexHull(px, hull);
  cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
  cv::fillConvexPoly(mask, hull, cv::Scalar(255));
  return mask;
}

// The obstacle the box describes: dimensions, footprint and distance along the walk
// (floor frame), and the fit's 1-sigma where its covariance is usable.
Obstacle ObstacleFromBox(const BoxFitResult& fit) {
  const Box& b = fit.box;
  Obstacle ob;
  ob.length = b.length();
  ob.width = b.width();
  ob.height = b.height();
  const auto corners = b.Corners();
  double xmin = 1e300, xmax = -1e300;
  for (int k = 0; k < 4; ++k) {
    ob.footprint_floor[k] = corners[k];
    xmin = std::min(xmin, corners[k].x());
    xmax = std::max(xmax, corners[k].x());
  }
  ob.distance = xmin;
  ob.extent_along_walk = xmax - xmin;
  if (fit.covariance_ok && AllFinite({fit.sigma_length, fit.sigma_width, fit.sigma_height})) {
    ob.sigma_length = fit.sigma_length;
    ob.sigma_width = fit.sigma_width;
    ob.sigma_height = fit.sigma_height;
  }
  return ob;
}

// Stage 7: the crossing decision on the obstacle's upper bound (decision_sigmas).
StageReport DecisionStage(const RobustOptions& o, Obstacle* ob) {
  StageTimer t;
  const double k = o.decision_sigmas;
  const double margin_h = k * ob->sigma_height.value_or(0.0);
  const double margin_x = k * std::max(ob->sigma_length.value_or(0.0), ob->sigma_width.value_or(0.0));
  ob->decision = Decide(o.robot, ob->height + margin_h, ob->extent_along_walk + margin_x);
  return {"decision", t.ms(),
          {{"crossable", ob->decision.crossable}, {"step_height", ob->decision.step_height},
           {"step_length", ob->decision.step_length}, {"height_margin", margin_h},
           {"extent_margin", margin_x}}};
}

Measurement MeasureOnce(const StereoInput& in, const RobustOptions& o, RobustDetails* details) {
  StageTimer total;
  RobustDetails local;
  RobustDetails& D = details ? *details : local;
  Measurement m;
  m.method = "robust";
  auto finish = [&](const std::string& reason) {
    m.reason = reason;
    m.total_ms = total.ms();
    return m;
  };

  // 1. Region of interest: the HSI segmentation's obstacle and the floor around it.
  RoiStage(in, o, &D, &m);
  // 2. Dense disparity over the ROI.
  m.disparity = DisparityStage(in, o, &D, &m);
  // 3. Point cloud.
  const RawPoints raw = PointCloudStage(in, m.disparity, o, &D, &m);
  // 4. Floor plane from the images (or calib.yml's).
  if (!FloorStage(in.calib, o, &D, &m)) return finish("floor_fit: " + D.floor.reason);
  // 5. The obstacle cluster above the floor, among the points the segmentation allows.
  const bool gated = o.use_segmentation && D.segmentation.found;
  const std::string no_obstacle = ClusterStage(in.calib, raw, gated, o, &D, &m);
  if (!no_obstacle.empty()) return finish(no_obstacle);
  m.mask = ObstacleMask(D.cluster.points, D.frame, in.calib, in.left.size());
  // 6. The box (Ceres), with its 1-sigma; the obstacle's region becomes its silhouette.
  std::vector<Eigen::Vector3d> ray_ends;
  const BoxFitContext ctx = BoxFitEvidence(in, gated, o, &D, &ray_ends);
  D.box = FitBox(D.cluster.points, ray_ends, ctx, o.box);
  m.stages.push_back({"box_fit", D.box.ms, D.box.Figures()});
  if (!D.box.ok) return finish("box_fit: " + D.box.reason);
  const cv::Mat box_mask = BoxMask(D.box.box, D.frame, in.calib, in.left.size());
  if (!box_mask.empty()) m.mask = box_mask;
  Obstacle ob = ObstacleFromBox(D.box);
  if (!AllFinite({ob.length, ob.width, ob.height, ob.distance, ob.extent_along_walk}))
    return finish("box_fit: the fit gave a non-finite value");
  // 7. Decision.
  m.stages.push_back(DecisionStage(o, &ob));
  m.obstacles.push_back(ob);
  return finish("");
}

}  // namespace

Measurement MeasureRobust(const StereoInput& input, const RobustOptions& options, RobustDetails* details) {
  options.Check();
  Measurement m = MeasureOnce(input, options, details);
  // Dim, noisy images can leave the refined disparities no obstacle: measure again from
  // SGBM's own sub-pixel disparities (unrefined_fallback).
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

}  // namespace stepover::pipeline
