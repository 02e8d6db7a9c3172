#include "pipeline/robust/robust_method.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/stage_timer.h"
#include "core/stats.h"
#include "pipeline/robust/box_result.h"
#include "pipeline/robust/floor_model.h"
#include "pipeline/robust/robust_pcl.h"
#include "pipeline/stereo/image_noise.h"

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
  STEPOVER_CHECK_GE(decision_sigmas_height, 0);
  STEPOVER_CHECK_GE(free_space_sigmas, 0.0);
  STEPOVER_CHECK_GE(free_space_floor_tol, 0.0);
  STEPOVER_CHECK_GE(unseen_sigma_px, 0.0);
  STEPOVER_CHECK_GE(unseen_max_seen, 0.0);
  STEPOVER_CHECK_GE(collapsed_extent, 0.0);
  if (collapsed_from_edges) collapsed_depth.Check();
  if (photo_refine) photo.Check();
  STEPOVER_CHECK_GE(floor_under_margin, 0.0);
  STEPOVER_CHECK_GE(floor_under_min_points, 0);
  STEPOVER_CHECK_GE(floor_under_min_fraction, 0.0);
  free_space.Check();
  STEPOVER_CHECK_GE(prior_height_sigma, 0.0);
  STEPOVER_CHECK_GE(prior_tilt_sigma_deg, 0.0);
  STEPOVER_CHECK_GE(floor_correlated_points, 1.0);
  STEPOVER_CHECK_GT(max_obstacle_height, 0.0);
  STEPOVER_CHECK_GT(max_disparity_frac, 0.0);
  STEPOVER_CHECK_LE(max_disparity_frac, 1.0);
  STEPOVER_CHECK_GE(horizon_margin_px, 0);
  STEPOVER_CHECK_GE(seg_max_rms_px, 0.0);
  STEPOVER_CHECK_GE(seg_min_cover, 0.0);
  STEPOVER_CHECK_GE(seg_max_patch_fraction, 0.0);
  STEPOVER_CHECK_GE(prior_sigmas, 0.0);
  if (prior_floor_update) prior_floor.Check();
  STEPOVER_CHECK_GT(max_box_size, 0.0);
  STEPOVER_CHECK_GE(geometric_merge_distance, 0.0);
  STEPOVER_CHECK_GT(geometric_max_extent, 0.0);
  STEPOVER_CHECK_GE(bridge_min_points, 1);
  STEPOVER_CHECK_GT(bridge_max_distance, 0.0);
  STEPOVER_CHECK_GE(bridge_min_row_overlap, 0.0);
  STEPOVER_CHECK_GE(bridge_min_rows, 0.0);
  STEPOVER_CHECK_GE(bridge_min_top, 0.0);
  STEPOVER_CHECK_GE(geometric_min_merge_points, 0);
  edges.Check();
}

namespace {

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
    // The HSI segmentation, from an obstacle-free floor patch (seg_max_patch_fraction;
    // ClusterStage returns to the first segmentation when the redone one leads to no
    // obstacle).
    D->segmentation = SegmentObstacleFreePatch(in.left, o.segmentation, &in.calib, o.seg_max_patch_fraction,
                                               &D->segmentation_first, &D->segmentation_repatched);
    fig["segmentation"] = D->segmentation.Figures();
    if (D->segmentation_repatched) fig["segmentation"]["patch_moved"] = true;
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
  D->num_disparities = o.sgbm.num_disparities;
  Plane believed;
  if (o.geometric_roi && BelievedFloor(in.calib, &believed)) {
    const MatchingWindow w = MatchingWindowOf(FloorModel::FromPlane(believed, in.calib), size.width, size.height,
                                              o.max_obstacle_height, o.max_disparity_frac, o.horizon_margin_px);
    roi = cv::Rect(0, w.first_row, size.width, size.height - w.first_row);
    D->num_disparities = std::max(16, (w.max_disparity - o.sgbm.min_disparity + 15) / 16 * 16);
    fig["from"] = "floor_prior";
    D->roi_from_prior = true;
  } else {
    fig["from"] = roi.area() == size.area() ? "full_image" : "segmentation";
  }
  D->roi = roi;
  fig["roi"] = {roi.x, roi.y, roi.width, roi.height};
  fig["num_disparities"] = D->num_disparities;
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
    SgbmOptions so = o.sgbm;
    so.num_disparities = D->num_disparities;
    D->sgbm = ComputeSgbmDisparity(in.left, in.right, roi_mask, so);
    // The left image's sensor noise (grey levels), for the record: smoothing the pair
    // before SGBM where it is high was tried and not kept (results/accuracy.md).
    StageTimer noise_timer;
    const double noise = EstimateImageNoise(in.left);
    D->sgbm.ms += noise_timer.ms();
    nlohmann::json f = D->sgbm.Figures();
    f["image_noise"] = noise;
    m->stages.push_back({"sgbm", D->sgbm.ms, f});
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
  PointCloudOptions co = o.cloud;
  co.outlier_removal = co.outlier_removal && !o.outliers_above_floor_only;
  D->cloud = BuildPointCloud(raw, co);
  D->cloud.ms += raw_ms;
  m->stages.push_back({"point_cloud", D->cloud.ms, D->cloud.Figures()});
  return raw;
}

// calib.yml's belief about its floor, to the sigmas it states (m, deg; each one it does not
// state, RobustOptions::prior_height_sigma or prior_tilt_sigma_deg): the tilt's is the
// larger of pitch's and roll's.
double BelievedHeightSigma(const StereoCalib& calib, const RobustOptions& o) {
  return calib.camera_height_sigma.value_or(o.prior_height_sigma);
}
double BelievedTiltSigmaDeg(const StereoCalib& calib, const RobustOptions& o) {
  return std::max(calib.pitch_sigma.value_or(o.prior_tilt_sigma_deg), calib.roll_sigma.value_or(o.prior_tilt_sigma_deg));
}

// Stage 4: the floor plane fitted to the cloud, or, when the fit is refused, calib.yml's
// (calib_floor_fallback), updated by the cloud (prior_floor_update). False when there is
// neither.
bool FloorStage(const StereoCalib& calib, const RobustOptions& o, RobustDetails* D, Measurement* m) {
  FloorFitOptions fo = o.floor;
  // calib.yml's floor holds the fit to prior_sigmas of its sigmas (those it states, else
  // prior_height_sigma and prior_tilt_sigma_deg, the belief the height's sigma takes too;
  // at least 1 cm and 1.5 deg): on a weakly textured floor RANSAC can take a box's face or
  // top, or the few textured patches, within the fixed tolerances (small_box_near's
  // refined disparities: a floor 39 mm high).
  D->floor_from_calib = false;  // MeasureRobust's second pass reuses the details
  D->prior_floor = PriorFloorResult();
  const double prior_h = BelievedHeightSigma(calib, o), prior_tilt = BelievedTiltSigmaDeg(calib, o);
  if (o.prior_sigmas > 0 && calib.floor_plane) {
    fo.max_prior_height = std::min(fo.max_prior_height, std::max(0.01, o.prior_sigmas * prior_h));
    fo.max_prior_angle_deg = std::min(fo.max_prior_angle_deg, std::max(1.5, o.prior_sigmas * prior_tilt));
  }
  D->floor = FitFloor(D->cloud.cloud, calib, fo);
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
    if (o.prior_floor_update) {
      // calib.yml's floor as a prior the cloud updates; its sigmas are the ones the
      // refusal above used, at least 0.1 mm and 0.01 deg (a belief stated exact).
      D->prior_floor = RefineFloorWithPrior(D->cloud.cloud.xyz, D->floor_plane, std::max(1e-4, prior_h),
                                            Deg2Rad(std::max(0.01, prior_tilt)), calib.f() * calib.baseline(),
                                            o.floor_correlated_points, o.prior_floor);
      if (D->prior_floor.applied) D->floor_plane = D->prior_floor.plane;
      fig["prior_update"] = D->prior_floor.Figures();
    }
  }
  fig["source"] = !D->floor_from_calib ? "fitted" : D->prior_floor.applied ? "calib_updated" : "calib";
  m->stages.push_back({"floor_fit", D->floor.ms, fig});
  D->frame = MakeFloorFrame(D->floor_plane);
  return true;
}

cv::Mat Dilated(const cv::Mat& mask, int r) {
  if (r <= 0) return mask.clone();
  cv::Mat out;
  cv::dilate(mask, out, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
  return out;
}

// A mask's convex hull, filled (a box's silhouette is convex).
cv::Mat HullMask(const cv::Mat& mask) {
  cv::Mat out = cv::Mat::zeros(mask.size(), CV_8U);
  std::vector<cv::Point> px, hull;
  cv::findNonZero(mask, px);
  if (px.empty()) return out;
  cv::convexHull(px, hull);
  cv::fillConvexPoly(out, hull, cv::Scalar(255));
  return out;
}

// The cluster's top (its 98th percentile height, m).
double ClusterTop(const ObstacleClusterResult& c) {
  std::vector<double> z;
  for (const auto& q : c.points) z.push_back(q.z());
  return z.empty() ? 0.0 : NthSmallestInPlace(&z, z.size() * 98 / 100);
}

// A cluster over the full frame's cloud (built without outlier removal when
// outliers_above_floor_only) filters its points above the floor with the cloud's SOR settings.
void FilterAboveFloor(const RobustOptions& o, ObstacleClusterOptions* co) {
  if (!o.outliers_above_floor_only || !o.cloud.outlier_removal) return;
  co->outlier_mean_k = o.cloud.sor_mean_k;
  co->outlier_stddev = o.cloud.sor_stddev;
}

// Stage 5a (geometric ROI): the nearest cluster above the floor in the walking path
// among all points, held to the stricter unsegmented_* thresholds.
void GeometricClusterStage(const StereoCalib& calib, const RobustOptions& o, RobustDetails* D) {
  ObstacleClusterOptions co = o.cluster;
  co.min_merge_points = o.geometric_min_merge_points;
  co.min_cluster_points = std::max(co.min_cluster_points, o.unsegmented_min_points);
  co.merge_distance = std::max(co.merge_distance, o.geometric_merge_distance);
  co.max_merged_extent = std::min(co.max_merged_extent, o.geometric_max_extent);
  FilterAboveFloor(o, &co);
  D->geometric_cluster = ClusterObstacle(D->cloud.cloud, D->frame, co, calib.f() * calib.baseline());
  ObstacleClusterResult& g = D->geometric_cluster;
  const double top = g.found ? ClusterTop(g) : 0.0;
  if (g.found && top < o.unsegmented_min_height) {
    g.found = false;
    g.reason = "the highest cluster is " + cv::format("%.1f", 1000 * top) + " mm high (< " +
               cv::format("%.0f", 1000 * o.unsegmented_min_height) + " mm)";
  }
}

// An untextured face leaves disparity on its vertical edges only: its horizontal ones are
// ambiguous along the rows, and its inside has nothing to match. Its two sides are then
// apart in the image, with nothing matched between them. A component of the above-floor
// pixels (`labels`, `n` of them, `keep` those already taken) joins the region `own` when
// (a) it holds at least bridge_min_points points, its centroid within bridge_max_distance
// (m, floor frame) of the geometric cluster's, its highest point at least bridge_min_top
// of the cluster's top (a box's vertical edge rises to its top; floor mismatches do not);
// (b) it spans at least bridge_min_rows of the first region's rows, and on at least
// bridge_min_row_overlap of its rows the region has pixels too; and (c) on those rows, at
// most bridge_max_floor_frac of the pixels between the two have a disparity on the floor
// (floor seen between them says they are two things). Repeated while components join (at
// most 4 rounds). Returns how many joined.
int BridgePlainFaces(const RawPoints& raw, const cv::Mat& above, const cv::Mat& labels, int n, const RobustOptions& o,
                     const RobustDetails& D, std::vector<char>* keep, cv::Mat* own) {
  const int W = above.cols, H = above.rows;
  int joined_total = 0;
  if (D.geometric_cluster.points.empty()) return 0;
  Eigen::Vector2d c0 = Eigen::Vector2d::Zero();
  for (const auto& p : D.geometric_cluster.points) c0 += p.head<2>();
  c0 /= double(D.geometric_cluster.points.size());
  const double cluster_top = ClusterTop(D.geometric_cluster);
  // Per pixel: 1 = a disparity on the floor, 2 = above it; per component, its points' centroid.
  cv::Mat seen = cv::Mat::zeros(above.size(), CV_8U);
  std::vector<Eigen::Vector2d> centroid(n, Eigen::Vector2d::Zero());
  std::vector<int> points(n, 0);
  std::vector<double> top(n, 0.0);
  for (size_t i = 0; i < raw.size(); ++i) {
    const int u = static_cast<int>(raw.uvd[i][0]), v = static_cast<int>(raw.uvd[i][1]);
    const bool up = above.at<uchar>(v, u) != 0;
    seen.at<uchar>(v, u) = up ? 2 : 1;
    const int l = labels.at<int>(v, u);
    if (up && l > 0) {
      const Eigen::Vector3d q = D.frame.FromCamera(raw.xyz[i]);
      centroid[l] += q.head<2>(), ++points[l], top[l] = std::max(top[l], q.z());
    }
  }
  // The candidates (enough points, high and near enough) and their column spans per row
  // (lo > hi: none).
  std::vector<int> cand, index(n, -1);
  for (int l = 1; l < n; ++l)
    if (!(*keep)[l] && points[l] >= o.bridge_min_points && top[l] >= o.bridge_min_top * cluster_top &&
        (centroid[l] / points[l] - c0).norm() <= o.bridge_max_distance)
      index[l] = static_cast<int>(cand.size()), cand.push_back(l);
  if (cand.empty()) return 0;
  std::vector<int> lo(cand.size() * H, W), hi(cand.size() * H, -1);
  for (int v = 0; v < H; ++v) {
    const int* lp = labels.ptr<int>(v);
    for (int u = 0; u < W; ++u)
      if (lp[u] > 0 && index[lp[u]] >= 0) {
        const size_t k = size_t(index[lp[u]]) * H + v;
        lo[k] = std::min(lo[k], u), hi[k] = std::max(hi[k], u);
      }
  }
  std::vector<int> olo(H), ohi(H);
  int own_rows = -1;  // the first region's rows
  for (int round = 0; round < 4; ++round) {
    int r = 0;
    for (int v = 0; v < H; ++v) {
      olo[v] = W, ohi[v] = -1;
      const uchar* op = own->ptr<uchar>(v);
      for (int u = 0; u < W; ++u)
        if (op[u]) olo[v] = std::min(olo[v], u), ohi[v] = std::max(ohi[v], u);
      r += olo[v] <= ohi[v];
    }
    if (own_rows < 0) own_rows = r;
    const int joined_before = joined_total;
    for (size_t c = 0; c < cand.size(); ++c) {
      const int l = cand[c];
      if ((*keep)[l]) continue;
      int rows = 0, shared = 0;
      long gap = 0, floor = 0;
      for (int v = 0; v < H; ++v) {
        const size_t k = c * H + v;
        if (lo[k] > hi[k]) continue;
        ++rows;
        if (olo[v] > ohi[v]) continue;
        ++shared;
        int a = 0, b = 0;  // the columns between, [a, b)
        if (lo[k] > ohi[v]) a = ohi[v] + 1, b = lo[k];
        else if (hi[k] < olo[v]) a = hi[k] + 1, b = olo[v];
        const uchar* sp = seen.ptr<uchar>(v);
        for (int u = a; u < b; ++u) floor += sp[u] == 1;
        gap += b - a;
      }
      if (rows < o.bridge_min_rows * own_rows || shared < o.bridge_min_row_overlap * rows ||
          double(floor) > o.bridge_max_floor_frac * double(gap))
        continue;
      (*keep)[l] = 1;
      ++joined_total;
      for (int v = 0; v < H; ++v) {  // its pixels, within its spans
        const size_t k = c * H + v;
        const int* lp = labels.ptr<int>(v);
        uchar* op = own->ptr<uchar>(v);
        for (int u = lo[k]; u <= hi[k]; ++u)
          if (lp[u] == l) op[u] = 255;
      }
    }
    if (joined_total == joined_before) break;
  }
  return joined_total;
}

// The geometric cluster's region, grown through the image: the hull of its pixels and of
// the connected parts (closed over 5 px) of the above-floor pixels they touch. An
// untextured box leaves disparity on its outline only, whose horizontal edges (ambiguous
// along the rows) scatter in depth and split the outline into 3D clusters (one per
// vertical edge) that the image still shows connected.
cv::Mat GeometricRegion(const StereoInput& in, const RawPoints& raw, const RobustOptions& o, const RobustDetails* D,
                        int* bridged) {
  const cv::Size size = in.left.size();
  const double fb = in.calib.f() * in.calib.baseline();
  cv::Mat above = cv::Mat::zeros(size, CV_8U);
  for (size_t i = 0; i < raw.size(); ++i) {
    const double z = D->frame.FromCamera(raw.xyz[i]).z();
    if (z < o.cluster.HeightThreshold(raw.xyz[i].z(), fb) || z > o.cluster.max_height) continue;
    above.at<uchar>(static_cast<int>(raw.uvd[i][1]), static_cast<int>(raw.uvd[i][0])) = 255;
  }
  cv::morphologyEx(above, above, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
  cv::Mat own = ObstacleMask(D->geometric_cluster.points, D->frame, in.calib, size);
  cv::Mat labels;
  const int n = cv::connectedComponents(above, labels, 8, CV_32S);
  std::vector<char> keep(n, 0);
  for (int v = 0; v < size.height; ++v)
    for (int u = 0; u < size.width; ++u)
      if (own.at<uchar>(v, u) && above.at<uchar>(v, u)) keep[labels.at<int>(v, u)] = 1;
  keep[0] = 0;
  for (int v = 0; v < size.height; ++v)
    for (int u = 0; u < size.width; ++u)
      if (keep[labels.at<int>(v, u)]) own.at<uchar>(v, u) = 255;
  *bridged = o.bridge_max_floor_frac >= 0 ? BridgePlainFaces(raw, above, labels, n, o, *D, &keep, &own) : 0;
  return HullMask(own);
}

// Stage 5b: the obstacle's region in the left image: the segmentation's mask when it
// found one (its outline places the box best where it is right; MeasureOnce refuses it
// when the box cannot explain it), else the geometric cluster's grown region; empty
// without either. Also the geometric region itself, and how much of it the
// segmentation covers.
void RegionStage(const StereoInput& in, const RawPoints& raw, const RobustOptions& o, RobustDetails* D) {
  const bool seg = o.use_segmentation && D->segmentation.found;
  D->obstacle_region.release();
  D->geometric_region.release();
  D->region_source.clear();
  D->seg_cover = 0;
  D->bridged = 0;
  if (D->geometric_cluster.found) {
    D->geometric_region = GeometricRegion(in, raw, o, D, &D->bridged);
    const int h_area = cv::countNonZero(D->geometric_region);
    if (seg && h_area > 0)
      D->seg_cover = cv::countNonZero(D->geometric_region & Dilated(D->segmentation.mask, 3)) / double(h_area);
  }
  if (seg && (D->geometric_region.empty() || D->seg_cover >= o.seg_min_cover)) {
    D->obstacle_region = D->segmentation.mask;
    D->region_source = "segmentation";
  } else if (!D->geometric_region.empty()) {
    D->obstacle_region = D->geometric_region;
    D->region_source = "geometry";
  }
}

// The obstacle's points: with a region, the cluster of those inside it dilated by
// mask_dilate_px (every cluster there is the obstacle's); without, the nearest cluster.
void GatedCluster(const StereoCalib& calib, const RawPoints& raw, const RobustOptions& o, bool unsegmented,
                  RobustDetails* D) {
  const bool gated = !D->obstacle_region.empty();
  const Cloud* candidates = &D->cloud.cloud;
  D->obstacle_gate.release();
  if (gated) {
    const cv::Mat gate = Dilated(D->obstacle_region, o.mask_dilate_px);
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
  co.merge_all = co.merge_all || gated;  // the region already chose one obstacle
  if (!gated) FilterAboveFloor(o, &co);
  if (unsegmented) co.min_cluster_points = std::max(co.min_cluster_points, o.unsegmented_min_points);
  D->cluster = ClusterObstacle(*candidates, D->frame, co, calib.f() * calib.baseline());
  if (gated) D->cluster.floor_points.clear();
}

// Stage 5: the obstacle's points above the floor, clustered; with a region (stage 5b),
// only those inside it dilated by mask_dilate_px (and every cluster there is the
// obstacle's). Returns the reason when there is none ("" when found).
std::string ClusterStage(const StereoInput& in, const RawPoints& raw, const RobustOptions& o, RobustDetails* D,
                         Measurement* m) {
  StageTimer t;
  const StereoCalib& calib = in.calib;
  const bool geometric = D->roi_from_prior;
  if (geometric) GeometricClusterStage(calib, o, D);
  bool gated = false, unsegmented = false;
  auto region_and_cluster = [&] {
    RegionStage(in, raw, o, D);
    gated = !D->obstacle_region.empty();
    unsegmented = !gated && o.use_segmentation && !D->segmentation.found;
    GatedCluster(calib, raw, o, unsegmented, D);
    if (!D->cluster.found && D->region_source == "segmentation" && !D->geometric_region.empty()) {
      // Nothing stands above the floor inside the segmentation's mask: the geometric region.
      D->obstacle_region = D->geometric_region;
      D->region_source = "geometry";
      GatedCluster(calib, raw, o, false, D);
    }
  };
  region_and_cluster();
  const bool patch_returned = !D->cluster.found && D->segmentation_repatched;
  if (patch_returned) {
    // The corner patch's segmentation leads to no obstacle: the first one's, as before.
    D->segmentation = D->segmentation_first;
    D->segmentation_repatched = false;
    region_and_cluster();
  }
  nlohmann::json fig = D->cluster.Figures();
  fig["gated_by_mask"] = gated;
  if (patch_returned) fig["segmentation_patch_returned"] = true;
  fig["region"] = D->region_source.empty() ? "none" : D->region_source;
  if (geometric) {
    fig["geometric_cluster"] = D->geometric_cluster.Figures();
    fig["segmentation_cover"] = D->seg_cover;
    fig["bridged"] = D->bridged;
  }
  if (gated) fig["gated_cloud"] = D->obstacle_cloud.Figures();
  m->stages.push_back({"cluster", t.ms(), fig});
  if (!D->cluster.found) {
    if (geometric && !D->geometric_cluster.found && !gated)
      return "cluster: no obstacle above the floor (" + D->geometric_cluster.reason + ") and no segmentation (" +
             D->segmentation.reason + ")";
    return "cluster: " + D->cluster.reason;
  }
  if (unsegmented && ClusterTop(D->cluster) < o.unsegmented_min_height)
    // Without a mask the disparity alone must show a clearer obstacle (unsegmented_min_height).
    return "cluster: the segmentation found no obstacle (" + D->segmentation.reason +
           ") and the highest cluster without it is " + cv::format("%.1f", 1000 * ClusterTop(D->cluster)) +
           " mm high (< " + cv::format("%.0f", 1000 * o.unsegmented_min_height) + " mm)";
  return "";
}

// The floor's height uncertainty under the obstacle (m), which moves its height one for
// one: calib.yml's floor is a belief with the sigmas it states (camera_height_sigma and
// the tilt sigma times the obstacle's distance; RobustOptions::prior_* where it states
// none); a fitted floor is known to its inliers' spread over their effective number (the
// cloud's neighbouring points share matching windows), its tilt to that over its extent.
double FloorHeightSigma(const StereoCalib& calib, const RobustOptions& o, const RobustDetails& D) {
  if (D.floor_from_calib && D.prior_floor.applied) {
    // The posterior's sigma under the obstacle: at its points' median (camera frame; a
    // point's height above the floor does not change the plane's error there).
    std::vector<double> xs, ys, zs;
    for (const auto& p : D.cluster.points) {
      const Eigen::Vector3d c = D.frame.ToCamera(p);
      xs.push_back(c.x()), ys.push_back(c.y()), zs.push_back(c.z());
    }
    if (xs.empty()) return D.prior_floor.HeightSigmaAt(Eigen::Vector3d::Zero());
    return D.prior_floor.HeightSigmaAt(Eigen::Vector3d(Median(xs), Median(ys), Median(zs)));
  }
  std::vector<double> dist;
  for (const auto& p : D.cluster.points) dist.push_back(std::hypot(p.x(), p.y()));
  const double distance = dist.empty() ? 0.0 : Median(dist);
  if (D.floor_from_calib)
    return std::hypot(BelievedHeightSigma(calib, o), distance * Deg2Rad(BelievedTiltSigmaDeg(calib, o)));
  const FloorFitResult& f = D.floor;
  const double n_eff = std::max(1.0, f.inliers / o.floor_correlated_points);
  const double offset = f.rms / std::sqrt(n_eff);
  const double tilt = f.minor_spread > 0 ? f.rms / (f.minor_spread * std::sqrt(n_eff)) : 0.0;
  return std::hypot(offset, distance * tilt);
}

// Stage 6's evidence besides the points: with a segmentation, the mask's outline in
// both images (silhouette) or the rays through a ring of pixels just outside it, cast
// to the floor (free space); without one, the rays to the cluster's floor points.
BoxFitContext BoxFitEvidence(const StereoInput& in, const cv::Mat& disparity, const std::array<EdgeImage, 2>* images,
                             const RawPoints& raw, const std::vector<Eigen::Vector3d>& on_floor,
                             const RobustOptions& o, RobustDetails* D, std::vector<Eigen::Vector3d>* ray_ends) {
  const StereoCalib& calib = in.calib;
  BoxFitContext ctx;
  ctx.left_center = D->frame.FromCamera(Eigen::Vector3d::Zero());
  ctx.right_center = D->frame.FromCamera(Eigen::Vector3d(calib.baseline(), 0, 0));
  ctx.focal = calib.f();
  ctx.baseline = calib.baseline();
  ctx.floor_height_sigma = FloorHeightSigma(calib, o, *D);
  ctx.baseline_sigma_rel = calib.baseline_sigma_rel.value_or(0.0);
  ctx.focal_sigma_rel = calib.focal_sigma_rel.value_or(0.0);
  ctx.seen_floor_margin = o.floor_under_margin;
  if (o.floor_under_min_points > 0)
    ctx.seen_floor_under = [&on_floor, &o](const Box& box) {
      const FloorUnderBox under = CountFloorUnderBox(box, on_floor, o.floor_under_margin, o.free_space_floor_tol);
      return FloorUnderBoxTooLarge(under, o.floor_under_min_points, o.floor_under_min_fraction) ? under.floor : 0;
    };
  *ray_ends = D->cluster.floor_points;
  const bool gated = !D->obstacle_region.empty();
  if (gated && o.silhouette) {
    ctx.silhouette = Outline(D->obstacle_region);
    if (o.silhouette_seen_floor && !D->obstacle_gate.empty())
      for (size_t i = 0; i < on_floor.size(); ++i) {
        if (!(std::abs(on_floor[i].z()) <= o.free_space_floor_tol)) continue;
        const int u = static_cast<int>(raw.uvd[i][0]), v = static_cast<int>(raw.uvd[i][1]);
        if (D->obstacle_gate.at<uchar>(v, u)) ctx.seen_floor.push_back(on_floor[i]);
      }
    if (o.silhouette_right && D->region_source == "segmentation") {
      D->segmentation_right = SegmentRightFromLeft(in.right, D->segmentation, o.segmentation,
                                                   o.sgbm.min_disparity + D->num_disparities);
      if (D->segmentation_right.found) ctx.silhouette_right = Outline(D->segmentation_right.mask);
    } else if (o.silhouette_right) {
      ctx.silhouette_right = RightHullOutline(D->obstacle_region, disparity);
    }
    if (images && D->region_source != "segmentation") {
      ctx.views[0] = ViewOf(D->frame, calib, false, in.left.cols, in.left.rows);
      ctx.views[1] = ViewOf(D->frame, calib, true, in.right.cols, in.right.rows);
      ctx.edge_images = {&(*images)[0], &(*images)[1]};
      ctx.edge_search = o.edges;
    }
    ctx.cx_right = calib.cx_right();
    ctx.floor_to_camera_R = D->frame.R;
    ctx.floor_origin = D->frame.origin;
    ctx.fx = calib.f(), ctx.fy = calib.P1(1, 1), ctx.cx = calib.cx(), ctx.cy = calib.cy();
  } else if (gated) {
    cv::Mat outer, inner;
    const int ko = 2 * o.ring_outer_px + 1, ki = 2 * o.ring_inner_px + 1;
    cv::dilate(D->obstacle_region, outer, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(ko, ko)));
    cv::dilate(D->obstacle_region, inner, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(ki, ki)));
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

// Stage 6: the box fit on the cluster and the region's evidence ("box_fit").
void FitBoxStage(const StereoInput& in, const cv::Mat& disparity, const RawPoints& raw,
                 const std::vector<Eigen::Vector3d>& on_floor, const RobustOptions& o, RobustDetails* D, Measurement* m) {
  std::vector<Eigen::Vector3d> ray_ends;
  std::optional<std::array<EdgeImage, 2>> images;
  if (o.geometric_edges && !D->obstacle_region.empty() && D->region_source != "segmentation")
    images = std::array<EdgeImage, 2>{EdgeImage::From(in.left, o.edges.smooth_sigma_px),
                                      EdgeImage::From(in.right, o.edges.smooth_sigma_px)};
  const BoxFitContext ctx = BoxFitEvidence(in, disparity, images ? &*images : nullptr, raw, on_floor, o, D, &ray_ends);
  D->box = FitBox(D->cluster.points, ray_ends, ctx, o.box);
  m->stages.push_back({"box_fit", D->box.ms, D->box.Figures()});
}

// Which left pixels see the floor (1): their point (`on_floor`: the raw points in the
// floor frame) lies within tol of the floor.
cv::Mat FloorSeen(const RawPoints& raw, const std::vector<Eigen::Vector3d>& on_floor, cv::Size size, double tol) {
  cv::Mat label(size, CV_8U, cv::Scalar(0));
  for (size_t i = 0; i < raw.size(); ++i) {
    const int u = static_cast<int>(std::lround(raw.uvd[i][0])), v = static_cast<int>(std::lround(raw.uvd[i][1]));
    if (u < 0 || v < 0 || u >= size.width || v >= size.height) continue;
    if (std::abs(on_floor[i].z()) <= tol) label.at<uchar>(v, u) = 1;
  }
  return label;
}

// A fit collapsed onto one face: its depth from the top's far edge in both images
// (collapsed_depth.h). The extended extent's 1-sigma is the edge's, with the face's own
// in quadrature; the other extent keeps the fit's; an extension its side edges did not
// verify stays a collapsed fit for the sigmas (collapsed_unverified). Figures under
// box_fit.collapsed_depth.
void ExtendCollapsedFit(const StereoInput& in, const cv::Mat& floor_seen, const RobustOptions& o, RobustDetails* D,
                        Measurement* m) {
  StageTimer t;
  const std::array<EdgeImage, 2> images = {EdgeImage::From(in.left, o.edges.smooth_sigma_px),
                                           EdgeImage::From(in.right, o.edges.smooth_sigma_px)};
  const std::array<BoxView, 2> views = {ViewOf(D->frame, in.calib, false, in.left.cols, in.left.rows),
                                        ViewOf(D->frame, in.calib, true, in.right.cols, in.right.rows)};
  const CollapsedDepthResult cd =
      ExtendCollapsedBox(D->box.box, o.collapsed_extent, views, {&images[0], &images[1]}, floor_seen, o.collapsed_depth);
  if (cd.applied) {
    D->collapsed_unverified = !cd.verified;
    BoxFitResult& b = D->box;
    const double sigma = std::hypot(cd.sigma, b.sigma_width);
    if (cd.extent > b.box.size_x) b.sigma_width = b.sigma_length, b.sigma_length = sigma;
    else b.sigma_width = sigma;
    b.box = cd.box;
  }
  for (StageReport& st : m->stages)
    if (st.name == "box_fit") {
      st.figures["collapsed_depth"] = cd.Figures();
      st.ms += t.ms();
    }
}

// The segmentation's component over the geometric region (dilated by 3 px), under the
// same floor reference, when it covers at least seg_min_cover of that region (else not
// found): where the component nearest the robot was a speck of the floor's texture before
// the box, this is the box.
HsiSegmentationResult OverlappingSegmentation(const StereoInput& in, const RobustOptions& o, const RobustDetails& D) {
  const cv::Mat gate = Dilated(D.geometric_region, 3);
  HsiSegmentationResult alt = SegmentObstacle(in.left, o.segmentation, &in.calib, &D.segmentation.floor, &gate);
  const double cover = alt.found ? cv::countNonZero(D.geometric_region & Dilated(alt.mask, 3)) /
                                       double(cv::countNonZero(D.geometric_region))
                                 : 0.0;
  if (cover < o.seg_min_cover) alt.found = false;
  return alt;
}

Measurement MeasureOnce(const StereoInput& in, const RobustOptions& o, RobustDetails* details) {
  // The PCL module is loaded (once per process, robust_pcl.h) before any timer starts:
  // the stages' milliseconds stay the work's alone.
  RobustPcl();
  StageTimer total;
  RobustDetails local;
  RobustDetails& D = details ? *details : local;
  D.collapsed_unverified = false;
  D.segmentation_repatched = false;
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
  // 5. The obstacle cluster above the floor, and its region in the image.
  const std::string no_obstacle = ClusterStage(in, raw, o, &D, &m);
  if (!no_obstacle.empty()) return finish(no_obstacle);
  m.mask = ObstacleMask(D.cluster.points, D.frame, in.calib, in.left.size());
  std::vector<Eigen::Vector3d> on_floor(raw.size());  // the raw points in the floor frame
  for (size_t i = 0; i < raw.size(); ++i) on_floor[i] = D.frame.FromCamera(raw.xyz[i]);
  // 6. The box (Ceres), with its 1-sigma; the obstacle's region becomes its silhouette.
  FitBoxStage(in, m.disparity, raw, on_floor, o, &D, &m);
  // The box fitted to another region replaces the one fitted now when it explains its
  // own region's outline at least twice as well; else everything returns as it was. The
  // stages: the new fit's named `tried` (with `figures` added), or, kept, "box_fit" with
  // the old one's renamed `replaced`; `why` names the kept region and `old` the fit it
  // replaced.
  auto refit_in = [&](const cv::Mat& region, const std::string& source, const char* tried, const char* replaced,
                      const std::string& why, const std::string& old, const nlohmann::json& figures) {
    const BoxFitResult old_box = D.box;
    const ObstacleClusterResult old_cluster = D.cluster;
    const cv::Mat old_region = D.obstacle_region, old_gate = D.obstacle_gate;
    const std::string old_source = D.region_source;
    D.obstacle_region = region;
    D.region_source = source;
    GatedCluster(in.calib, raw, o, false, &D);
    bool keep = false;
    if (D.cluster.found) {
      FitBoxStage(in, m.disparity, raw, on_floor, o, &D, &m);
      keep = D.box.ok && D.box.silhouette_rms_px < 0.5 * old_box.silhouette_rms_px;
      m.stages.back().name = tried;
      m.stages.back().figures.update(figures);
      m.stages.back().figures["kept"] = keep;
    }
    if (keep) {
      m.stages[m.stages.size() - 2].name = replaced;
      m.stages.back().name = "box_fit";
      m.stages.back().figures["region"] =
          why + " (the " + old + " fit left its outline " + cv::format("%.1f", old_box.silhouette_rms_px) + " px off)";
    } else {
      D.box = old_box;
      D.cluster = old_cluster;
      D.obstacle_region = old_region;
      D.obstacle_gate = old_gate;
      D.region_source = old_source;
    }
    return keep;
  };
  // A segmentation region the box cannot explain (a floor area, a shadow the disparity
  // could not cut) gives way to the geometric one (seg_max_rms_px).
  if (D.box.ok && !D.geometric_region.empty() && D.region_source == "segmentation" &&
      D.box.silhouette_rms_px > o.seg_max_rms_px)
    refit_in(D.geometric_region, "geometry", "box_fit_geometry", "box_fit_segmentation", "geometry", "segmentation's",
             nlohmann::json::object());
  // A geometric region the box cannot explain either (the box's faces gave no disparity,
  // its region is their outline's fragments), taken because the segmentation's nearest
  // component covered too little of it, gives way to the segmentation's component over it
  // (seg_rechoose).
  if (D.box.ok && D.region_source == "geometry" && o.seg_rechoose && o.use_segmentation && D.segmentation.found &&
      D.seg_cover < o.seg_min_cover && D.box.silhouette_rms_px > o.seg_max_rms_px) {
    HsiSegmentationResult alt = OverlappingSegmentation(in, o, D);
    if (alt.found) {
      const nlohmann::json alt_fig = {{"mask_area", alt.mask_area},
                                      {"bbox", {alt.bbox.x, alt.bbox.y, alt.bbox.width, alt.bbox.height}}};
      HsiSegmentationResult first = std::move(D.segmentation);
      D.segmentation = std::move(alt);
      if (!refit_in(D.segmentation.mask, "segmentation", "box_fit_overlapping_segmentation", "box_fit_geometry",
                    "the segmentation's component over the geometric region", "geometric",
                    {{"segmentation_overlapping", alt_fig}}))
        D.segmentation = std::move(first);
    }
  }
  if (!D.box.ok) return finish("box_fit: " + D.box.reason);
  const cv::Mat floor_seen = FloorSeen(raw, on_floor, in.left.size(), o.free_space_floor_tol);
  if (o.collapsed_from_edges && D.box.box.size_y < o.collapsed_extent) ExtendCollapsedFit(in, floor_seen, o, &D, &m);
  if (o.photo_refine) {
    StageTimer t;
    const Box before = D.box.box;
    const PhotoRefineResult pr =
        RefineBoxPhotometric(in.left, in.right, in.calib, D.frame, before, D.box.mean_depth, o.photo);
    D.box.box = pr.box;
    if (pr.swapped) {
      // The refined box's length is the fitted box's width: the sigmas follow their extents.
      std::swap(D.box.sigma_length, D.box.sigma_width);
      std::swap(D.box.sigma_length_cov, D.box.sigma_width_cov);
    }
    nlohmann::json f = pr.Figures();
    f["size_before"] = {before.size_x, before.size_y};
    f["size_after"] = {pr.box.size_x, pr.box.size_y};
    for (StageReport& st : m.stages)
      if (st.name == "box_fit") {
        st.figures["photo_refine"] = f;
        st.ms += t.ms();
      }
  }
  const cv::Mat box_mask = BoxMask(D.box.box, D.frame, in.calib, in.left.size());
  if (!box_mask.empty()) m.mask = box_mask;
  Obstacle ob = ObstacleFromBox(D.box);
  if (!AllFinite({ob.length, ob.width, ob.height, ob.distance, ob.extent_along_walk}))
    return finish("box_fit: the fit gave a non-finite value");
  if (std::max({ob.length, ob.width, ob.height}) > o.max_box_size)
    return finish("box_fit: the fitted box is " + cv::format("%.2f x %.2f x %.2f", ob.length, ob.width, ob.height) +
                  " m, larger than any obstacle (max_box_size " + cv::format("%.1f", o.max_box_size) + " m)");
  // 7. Decision, on the upper bound: each extent's sigma at least what the free space
  // around the box leaves open.
  StageTimer free_timer;
  nlohmann::json free_figures;
  if (o.free_space_sigmas > 0 && ob.sigma_length && ob.sigma_width) {
    const FreeSpaceRoom room =
        FreeSpaceAround(D.box.box, floor_seen, D.frame,
                        in.calib.f(), in.calib.P1(1, 1), in.calib.cx(), in.calib.cy(), in.calib.baseline(),
                        o.free_space);
    const bool x_is_length = D.box.box.size_x >= D.box.box.size_y;
    free_figures = BoundSigmasByFreeSpace(room, x_is_length, o.free_space_sigmas, o.free_space_height,
                                          o.collapsed_extent, o.free_space, &ob, D.collapsed_unverified);
    if (o.unseen_sigma_px > 0)
      free_figures["unseen"] = WidenUnseenExtents(room, x_is_length, o.unseen_max_seen,
                                                  o.unseen_sigma_px * D.box.mean_depth / in.calib.f(), &ob);
  }
  if (o.floor_under_min_points > 0 && ob.sigma_length && ob.sigma_width) {
    const FloorUnderBox under =
        CountFloorUnderBox(D.box.box, on_floor, o.floor_under_margin, o.free_space_floor_tol);
    const nlohmann::json fig =
        BoundSigmasByFloorUnderBox(under, o.floor_under_min_points, o.floor_under_min_fraction, &ob);
    if (free_figures.is_null()) free_figures = nlohmann::json::object();
    free_figures["floor_under_box"] = fig;
  }
  const double free_ms = free_timer.ms();
  m.stages.push_back(DecideOnUpperBound(o.robot, o.decision_sigmas, o.decision_sigmas_height, &ob));
  if (!free_figures.is_null()) {
    m.stages.back().figures["free_space"] = free_figures;
    m.stages.back().ms += free_ms;
  }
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
