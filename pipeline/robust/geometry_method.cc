#include "pipeline/robust/geometry_method.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/stage_timer.h"
#include "core/stats.h"
#include "pipeline/robust/box_result.h"

namespace stepover::pipeline {

GeometryOptions::GeometryOptions() {
  // Dense matching for geometry: SGBM's own sub-pixel disparities, kept where the
  // left-right check agrees, without the uniqueness test and the speckle filter that
  // empty weakly textured faces. Provisional: not yet chosen on the broad sweep's tune
  // half (bench/matcher_study.cc measures the candidates).
  sgbm.refine_radius = 0;
  sgbm.uniqueness_ratio = 0;
  sgbm.speckle_window = 0;
  sgbm.edge_erode = 0;
}

void GeometryOptions::Check() const {
  sgbm.Check();
  STEPOVER_CHECK_GT(max_obstacle_height, 0.0);
  STEPOVER_CHECK_GT(max_disparity_frac, 0.0);
  STEPOVER_CHECK_LE(max_disparity_frac, 1.0);
  STEPOVER_CHECK_GE(horizon_margin_px, 0);
  prior.Check();
  floor_map.Check();
  STEPOVER_CHECK_GE(floor_sample_step, 1);
  ransac.Check();
  obstacle.Check();
  cloud.Check();
  box.Check();
  edges.Check();
  STEPOVER_CHECK_GE(decision_sigmas, 0.0);
}

namespace {

FloorPriorSigmas PriorSigmasOf(const StereoCalib& calib, const FloorPriorSigmas& defaults) {
  FloorPriorSigmas s = defaults;
  if (calib.camera_height_sigma) s.height = *calib.camera_height_sigma;
  if (calib.pitch_sigma) s.pitch_deg = *calib.pitch_sigma;
  if (calib.roll_sigma) s.roll_deg = *calib.roll_sigma;
  return s;
}

// Stage 1: the rows that can hold the floor or an obstacle on it (below the horizon,
// unless an obstacle may be taller than the camera), and the disparities an obstacle
// there can have (from the floor prior's nearest visible floor), then SGBM.
cv::Mat DisparityStage(const StereoInput& in, const GeometryOptions& o, GeometryDetails* D, Measurement* m) {
  const int W = in.left.cols, H = in.left.rows;
  StageTimer t;
  int first_row = 0;
  int max_disp = static_cast<int>(o.max_disparity_frac * W);
  nlohmann::json fig;
  if (D->has_prior) {
    const MatchingWindow w =
        MatchingWindowOf(D->floor_prior, W, H, o.max_obstacle_height, o.max_disparity_frac, o.horizon_margin_px);
    first_row = w.first_row;
    max_disp = w.max_disparity;
    fig["prior_floor_disparity_bottom"] = w.floor_disparity_bottom;
  }
  D->rows_matched_from = first_row;
  SgbmOptions so = o.sgbm;
  so.min_disparity = 0;
  so.num_disparities = std::max(16, (max_disp + 15) / 16 * 16);
  cv::Mat roi(H, W, CV_8U, cv::Scalar(0));
  roi.rowRange(first_row, H).setTo(255);
  cv::Mat disparity;
  if (o.precomputed_disparity.empty()) {
    D->sgbm = ComputeSgbmDisparity(in.left, in.right, roi, so);
    disparity = D->sgbm.disparity;
    fig.update(D->sgbm.Figures());
  } else {
    STEPOVER_CHECK(o.precomputed_disparity.type() == CV_32F && o.precomputed_disparity.size() == in.left.size());
    disparity = cv::Mat(H, W, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
    o.precomputed_disparity.rowRange(first_row, H).copyTo(disparity.rowRange(first_row, H));
    fig["precomputed"] = true;
  }
  fig["first_row"] = first_row;
  fig["num_disparities"] = so.num_disparities;
  m->stages.push_back({"disparity", o.precomputed_disparity.empty() ? D->sgbm.ms : t.ms(), fig});
  return disparity;
}

// Stage 2: the floor. With a prior, its MAP fit on the disparities; without one (or when
// the prior's gate holds no floor) PCL's RANSAC plane on the sampled cloud, then the MAP
// fit around it. False when there is no floor at all.
bool FloorStage(const StereoInput& in, const cv::Mat& disparity, const GeometryOptions& o, GeometryDetails* D,
                Measurement* m) {
  StageTimer t;
  const StereoCalib& calib = in.calib;
  std::vector<FloorSample> samples;
  for (int v = D->rows_matched_from; v < disparity.rows; v += o.floor_sample_step) {
    const float* dp = disparity.ptr<float>(v);
    for (int u = 0; u < disparity.cols; u += o.floor_sample_step)
      if (std::isfinite(dp[u]) && dp[u] > 0) samples.push_back({float(u), float(v), dp[u]});
  }
  nlohmann::json fig;
  fig["samples"] = samples.size();
  bool fitted = false;
  if (D->has_prior) {
    D->floor_map = FitFloorMap(samples, D->floor_prior, o.floor_map);
    fitted = D->floor_map.fitted;
    D->floor_source = fitted ? "fitted" : "prior";
  }
  if (!fitted) {
    // RANSAC on the cloud of the samples (the floor is the dominant plane below the horizon).
    RawPoints raw;
    const double fb = calib.f() * calib.baseline();
    for (const FloorSample& s : samples) {
      const double z = fb / (s.d + calib.doffs());
      if (!(z > 0) || z > o.cloud.max_depth) continue;
      raw.xyz.emplace_back((s.u - calib.cx()) * z / calib.f(), (s.v - calib.cy()) * z / calib.P1(1, 1), z);
    }
    Cloud cloud;
    cloud.xyz = raw.xyz;
    D->ransac = FitFloor(cloud, calib, o.ransac);
    fig["ransac"] = D->ransac.Figures();
    if (D->ransac.ok) {
      // The RANSAC plane as the prior of a MAP fit (its own spread: a few mm, tenths of a degree).
      FloorPriorSigmas rs;
      rs.height = 0.003, rs.pitch_deg = 0.3, rs.roll_deg = 0.3;
      FloorModel start = FloorModel::FromPlane(D->ransac.plane, calib);
      start.cov = PriorCovariance(D->ransac.plane, calib, rs);
      D->floor_map = FitFloorMap(samples, start, o.floor_map);
      D->floor_source = "ransac";
      fitted = true;
    } else if (!D->has_prior) {
      fig["reason"] = "no floor prior (calib.yml has no floor_plane) and no floor plane found: " + D->ransac.reason;
      m->stages.push_back({"floor", t.ms(), fig});
      return false;
    }
  }
  D->floor = D->floor_map.model;
  D->frame = MakeFloorFrame(D->floor.ToPlane());
  fig.update(D->floor_map.Figures());
  fig["source"] = D->floor_source;
  m->stages.push_back({"floor", t.ms(), fig});
  return true;
}

// Stage 4: the obstacle region's points, left camera frame, VoxelGrid + outlier removal.
void PointCloudStage(const StereoInput& in, const cv::Mat& disparity, const GeometryOptions& o, GeometryDetails* D,
                     Measurement* m) {
  StageTimer t;
  cv::Mat d(disparity.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  disparity.copyTo(d, D->obstacle.region);
  const RawPoints raw = PointsFromDisparity(d, in.left, in.calib, o.cloud);
  const double raw_ms = t.ms();
  D->cloud = BuildPointCloud(raw, o.cloud);
  D->cloud.ms += raw_ms;
  m->stages.push_back({"point_cloud", D->cloud.ms, D->cloud.Figures()});
}

// Stage 5's evidence: the cameras, the region's hull as a first silhouette in both views
// (the right one from the region's disparities), the gradient images, and what the floor
// and the calibration leave uncertain.
BoxFitContext BoxFitEvidence(const StereoInput& in, const cv::Mat& disparity, const GeometryOptions& o,
                             const GeometryDetails& D, const std::array<EdgeImage, 2>& images) {
  const StereoCalib& calib = in.calib;
  BoxFitContext ctx;
  ctx.left_center = D.frame.FromCamera(Eigen::Vector3d::Zero());
  ctx.right_center = D.frame.FromCamera(Eigen::Vector3d(calib.baseline(), 0, 0));
  ctx.focal = calib.f();
  ctx.baseline = calib.baseline();
  ctx.cx_right = calib.cx_right();
  ctx.floor_to_camera_R = D.frame.R;
  ctx.floor_origin = D.frame.origin;
  ctx.fx = calib.f(), ctx.fy = calib.P1(1, 1), ctx.cx = calib.cx(), ctx.cy = calib.cy();
  std::vector<cv::Point2f> left_hull;
  for (const cv::Point& q : D.obstacle.hull_points) left_hull.emplace_back(q.x, q.y);
  ctx.silhouette = SamplePolygon(left_hull, 2.0);
  ctx.silhouette_right = RightHullOutline(D.obstacle.region, disparity);
  ctx.views[0] = ViewOf(D.frame, calib, false, in.left.cols, in.left.rows);
  ctx.views[1] = ViewOf(D.frame, calib, true, in.right.cols, in.right.rows);
  ctx.edge_images = {&images[0], &images[1]};
  ctx.edge_search = o.edges;
  ctx.baseline_sigma_rel = calib.baseline_sigma_rel.value_or(0.0);
  ctx.focal_sigma_rel = calib.focal_sigma_rel.value_or(0.0);
  return ctx;
}

// The floor's height uncertainty under a point of the obstacle (m): the fit's covariance
// of theta carried to the plane's offset there, to first order.
double FloorHeightSigmaAt(const FloorModel& floor, const Eigen::Vector3d& x_cam) {
  const double eps = 1e-3;
  Eigen::Vector3d J;
  for (int k = 0; k < 3; ++k) {
    FloorModel a = floor, b = floor;
    const double step = eps * std::max(1.0, std::abs(floor.theta[k]));
    a.theta[k] += step, b.theta[k] -= step;
    const Plane pa = a.ToPlane(), pb = b.ToPlane();
    J[k] = (pa.SignedDistance(x_cam) - pb.SignedDistance(x_cam)) / (2 * step);
  }
  return std::sqrt(std::max(0.0, J.dot(floor.cov * J)));
}

}  // namespace

Measurement MeasureGeometry(const StereoInput& in, const GeometryOptions& o, GeometryDetails* details) {
  o.Check();
  StageTimer total;
  GeometryDetails local;
  GeometryDetails& D = details ? *details : local;
  Measurement m;
  m.method = "geometry";
  auto finish = [&](const std::string& reason) {
    m.reason = reason;
    m.total_ms = total.ms();
    return m;
  };
  Plane prior_plane;
  D.has_prior = BelievedFloor(in.calib, &prior_plane);
  if (D.has_prior) {
    D.floor_prior = FloorModel::FromPlane(prior_plane, in.calib);
    D.floor_prior.cov = PriorCovariance(prior_plane, in.calib, PriorSigmasOf(in.calib, o.prior));
  }

  // 1. Dense disparity below the horizon.
  m.disparity = DisparityStage(in, o, &D, &m);
  // 2. The floor, from the disparities and the prior.
  if (!FloorStage(in, m.disparity, o, &D, &m)) return finish("floor: no floor prior and no floor found");
  // 3. What stands above it.
  D.obstacle = FindObstacleAboveFloor(m.disparity, D.floor, D.floor_map.residual_sigma_px, o.obstacle);
  m.stages.push_back({"obstacle", D.obstacle.ms, D.obstacle.Figures()});
  if (!D.obstacle.found) return finish("obstacle: " + D.obstacle.reason);
  m.mask = D.obstacle.hull;
  // 4. Its points.
  PointCloudStage(in, m.disparity, o, &D, &m);
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(D.cloud.cloud.size());
  for (const auto& x : D.cloud.cloud.xyz) pts.push_back(D.frame.FromCamera(x));
  // 5. The box, on the points, the silhouette and the image edges of both views.
  const std::array<EdgeImage, 2> images = {EdgeImage::From(in.left, o.edges.smooth_sigma_px),
                                           EdgeImage::From(in.right, o.edges.smooth_sigma_px)};
  BoxFitContext ctx = BoxFitEvidence(in, m.disparity, o, D, images);
  if (!pts.empty()) {
    // The floor's uncertainty under the box's top (its points' median, camera frame).
    std::vector<double> xs, ys, zs;
    for (const auto& x : D.cloud.cloud.xyz) xs.push_back(x.x()), ys.push_back(x.y()), zs.push_back(x.z());
    ctx.floor_height_sigma = FloorHeightSigmaAt(D.floor, Eigen::Vector3d(Median(xs), Median(ys), Median(zs)));
  }
  D.box = FitBox(pts, {}, ctx, o.box);
  m.stages.push_back({"box_fit", D.box.ms, D.box.Figures()});
  if (!D.box.ok) return finish("box_fit: " + D.box.reason);
  const cv::Mat box_mask = BoxMask(D.box.box, D.frame, in.calib, in.left.size());
  if (!box_mask.empty()) m.mask = box_mask;
  Obstacle ob = ObstacleFromBox(D.box);
  if (!AllFinite({ob.length, ob.width, ob.height, ob.distance, ob.extent_along_walk}))
    return finish("box_fit: the fit gave a non-finite value");
  // 6. Decision.
  m.stages.push_back(DecideOnUpperBound(o.robot, o.decision_sigmas, o.decision_sigmas, &ob));
  m.obstacles.push_back(ob);
  return finish("");
}

}  // namespace stepover::pipeline
