#pragma once
// The box fit of the robust method (issue 4.5). Initial box: cv::minAreaRect of the
// obstacle points projected on the floor and a high percentile of their heights. Then
// Ceres refines (centre x, y, yaw, length, width, height) of a box standing on the
// floor, minimising a robust (Cauchy or Huber) point-to-surface distance over the
// faces the cameras see, plus a free-space term: the rays to floor points seen past
// the box must not pass through it (the only evidence for the hidden faces). The
// 1-sigma of length, width and height comes from ceres::Covariance. Ceres stays in box_fit.cc.
#include <array>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/geometry.h"
#include "pipeline/robust/box_edges.h"

namespace stepover::pipeline {

struct BoxFitOptions {
  double height_percentile = 0.98;  // initial height: this quantile of the points' heights
  std::string loss = "cauchy";      // "cauchy", "huber" or "none"
  double loss_scale = 0.002;        // robust loss scale (m): about the points' noise
  bool free_space = true;           // add the free-space rays
  double free_space_margin = 0.03;  // floor points within this of the initial footprint give rays (m)
  double free_space_stop = 0.004;   // a ray stops this short of its floor point (m): floor noise
  double free_space_weight = 1.0;   // weight of a ray's residual against a surface point's
  // Silhouette term (when the context has a silhouette): every boundary pixel of the
  // obstacle's mask should lie on the outline of the projected box (the convex hull of
  // its 8 projected corners). Residuals in px, times mean depth / f (metres), times this.
  double silhouette_weight = 10.0;
  // At most this many outline points per view (evenly subsampled): a box's outline at
  // 640x480 has 200-450 (every 2 px), a floor area taken for the obstacle thousands, and
  // its fits then ran to the iteration limit. On the broad tune half, 4000 -> 1000 took
  // the robust method's CPU from 461 to 329 s (box fits 228 -> 100 s), moved no pair
  // worse by > 3 mm and 2 better.
  int max_silhouette_points = 1000;
  // Weight of a point's in-plane excess (how far beyond a face's edge it lies) against
  // its distance to the face's plane: with a silhouette the outline places the edges
  // and points near edges (SGBM's fattened borders) should not; 1 = plain point-to-face.
  double edge_excess_weight = 0.3;
  int max_points = 20000;           // obstacle points used (evenly subsampled beyond)
  int max_rays = 20000;             // free-space rays used
  // A fit that stands on seen floor (BoxFitContext::seen_floor_under) is solved again from
  // the initial box with the points of BoxFitContext::seen_floor (subsampled to
  // max_seen_floor_points) costing their depth inside its footprint shrunk by the context's
  // seen_floor_margin (robust loss; each weighted as a surface point times
  // seen_floor_weight). That fit is kept when it no longer stands on seen floor (under the
  // count that flags a box too large) and its footprint shrunk by the margin is not empty.
  // The image-edge rounds after it do not carry the term; the decision's own floor-under
  // test (box_result.h) sees where they move the box back.
  bool seen_floor_refit = true;
  int max_seen_floor_points = 3000;
  double seen_floor_weight = 1.0;
  int max_iterations = 100;         // Ceres iterations
  // The residual blocks of a problem share what they compute from the parameters alone
  // once per evaluation (each view's projected box and hull, the yaw's cosine and sine;
  // box_fit.cc SharedPerEvaluation), which gives the same numbers as computing it in every
  // block. Off: every block computes it (the test that they agree).
  bool share_per_evaluation = true;
  bool covariance = true;           // compute the 1-sigma from ceres::Covariance
  // ceres::Covariance treats every residual as independent; neighbouring points share
  // a matching window, so the covariance is inflated by this many points per
  // independent sample (about the SGBM window area over the voxel footprint).
  double correlated_points = 9.0;
  // Systematic terms added in quadrature: edge position (px) for length/width, and
  // disparity bias (px) for height, turned into metres at the box's depth. The edges
  // come from a binary mask: +-0.5 px quantisation, and the HSI segmentation's 4x4
  // neighbourhood mean grows it by ~0.7 px (measured on paper_box), so ~1 px each.
  // The disparity bias: 0.08 px on the broad sweep's tune half (with 0.05, once the
  // floor is fitted over the full frame and its own term all but vanishes, |e| <= 2
  // sigma held for 88 % of heights there and 89 % on the default sweep).
  double edge_sigma_px = 1.0;
  double disparity_bias_px = 0.08;
  // With a silhouette, the length's and width's edge terms come from how far the box's
  // projected outline moves when each face moves (box_fit.cc ExtentEdgeSigma): a face
  // seen obliquely or not at all places its extent worse (at most max_edge_sigma, m);
  // never less than the frontal term above.
  bool projected_edge_sigma = true;
  double max_edge_sigma = 0.5;
  // The outline the fit leaves unexplained: a fit placed by the silhouette alone (no image
  // edges) whose outline's robust scale (silhouette_scale_px, 1.4826 x the median
  // distance) exceeds silhouette_sigma_px does not explain its evidence, and each extent,
  // bounded by two outline edges, is uncertain by that excess at the box's depth
  // (sqrt(scale^2 - silhouette_sigma_px^2) Z / f, in quadrature). The median, not the RMS:
  // a shadow along one side leaves a good fit's RMS 13-21 px (default sweep) while most of
  // its outline fits. A fit placed by image edges is judged by them instead (its outline
  // is the region's, weighted down). Rejected: the term also for edge fits whose edges'
  // robust scale exceeds 0.3 px (on tune, edge fits at 0-0.3 px were 0.4-1.4 mm off, at
  // 0.4-0.8 px 10 mm; W within 2 sigma 86 -> 88 % on tune, 80 -> 81 % on test, decisions
  // unchanged), because it broke the CI gate: ci_broad's width 1-sigma coverage rose to 20
  // of 24 runs, over the 80 % goal.
  bool outline_sigma = true;
  // When the fit leaves the silhouette further than this (RMS, px) from the projected box,
  // it is a local minimum (the cluster held only part of the box: an edge, one lit face):
  // restart from the silhouette's own box, at the initial yaw and turned 90 deg, and keep
  // a restart only when its RMS is under restart_gain times the kept one's. Good fits sit
  // under 1 px; a mask with a shadow or a hole leaves a good fit a few px off, and a
  // restart that hugs such a mask is worse in 3D (measured on the default sweep), hence
  // the high trigger. 0 = never.
  double restart_silhouette_px = 10.0;
  double restart_gain = 0.5;
  // A restart with more seen floor under it than the first fit (BoxFitContext::
  // seen_floor_under) is not kept: it hugs a region that holds floor. Broad tune half: 3
  // runs change, none for the worse (r064 L 632 -> 79 mm, r286 443 -> 0.1 mm, r227 566 ->
  // 572 mm), L / W p95 40 / 73 -> 36 / 49 mm; test half: 1 (r060 L 467 -> 245 mm); default
  // sweep: 2 (W 38 -> 0.3 mm).
  bool restart_floor_veto = true;
  // The points' minimum-area rectangle can take a box's yaw from its outline's diagonal
  // (a plain box whose points are its edges, a cluster that holds part of it) and the fit
  // stays in that basin. A second start turned this far from it (deg; the extents the
  // points' own in that frame) is solved too, and kept when its cost is under
  // diagonal_gain times the first fit's. 0 = none. Chosen on the broad tune half (see
  // results/accuracy.md): of 234 fits, 24 took a yaw over 5 deg off; with the 45 deg
  // start 13, none made worse.
  double diagonal_start_deg = 45.0;
  double diagonal_gain = 0.9;
  // The turned start's solve gives up when, diagonal_abandon_after iterations in, its cost
  // is still over diagonal_abandon_ratio times the first fit's. On the tune half no kept
  // turned fit was over 2 times the first's cost at iteration 10; the rule drops 39 % of
  // the turned solves' iterations (a solve takes 60 at the median). It changes no result on
  // the tune or test half, and two runs of the default sweep (default_123's height by 3 mm).
  int diagonal_abandon_after = 10;
  double diagonal_abandon_ratio = 2.0;
  // Image edges (when the context has edge images): rounds of "find the image edges near
  // the box's projected visible edges (box_edges.h), then solve", each searching this far
  // (px); from then on every residual is whitened by its own robust scale (points in m,
  // edges and silhouette in px), so that the covariance is the parameters' own.
  std::vector<double> edge_search_px = {5.0, 3.0, 2.0};
  double edge_loss_sigmas = 2.5;       // Cauchy scale of a whitened residual
  double silhouette_sigma_px = 2.5;    // the geometric outline's placement noise (px)
  double silhouette_weight_with_edges = 0.25;  // its weight once edges place the box
  int min_edge_targets = 12;           // fewer: keep the silhouette's fit
  void Check() const;
};

// Where the cameras are (floor frame), for visibility and free-space rays.
struct BoxFitContext {
  Eigen::Vector3d left_center = Eigen::Vector3d::Zero();
  Eigen::Vector3d right_center = Eigen::Vector3d::Zero();
  double focal = 600;      // px
  double baseline = 0.06;  // m
  // Optional silhouette: boundary pixels of the obstacle's mask in the left image, and
  // what projects the floor frame into it (camera = R^T x + origin; pinhole fx, fy, cx, cy).
  std::vector<Eigen::Vector2d> silhouette;
  std::vector<Eigen::Vector2d> silhouette_right;  // the same in the right image (may be empty)
  double cx_right = 319.5;                        // the right view's principal point x
  Eigen::Matrix3d floor_to_camera_R = Eigen::Matrix3d::Identity();  // FloorFrame::R
  Eigen::Vector3d floor_origin = Eigen::Vector3d::Zero();           // FloorFrame::origin
  double fx = 600, fy = 600, cx = 319.5, cy = 239.5;
  // Optional image edges: both rectified views (floor frame to pixels) and their gradient
  // images (box_edges.h); both null: no edge term.
  std::array<BoxView, 2> views;
  std::array<const EdgeImage*, 2> edge_images = {nullptr, nullptr};
  EdgeSearchOptions edge_search;
  // Error sources the fit cannot see, added in quadrature to its 1-sigma: the floor's
  // height under the box (m, from the floor fit), and the calibration's relative errors
  // of baseline and focal length (every length scales with them).
  double floor_height_sigma = 0;
  double baseline_sigma_rel = 0, focal_sigma_rel = 0;
  // Optional: how much floor the cameras see under a box (floor frame): the number of
  // seen floor points inside its footprint (no point under a solid box can be seen), 0
  // below the count that says a box is too large (BoxFitOptions::restart_floor_veto,
  // seen_floor_refit).
  std::function<int(const Box&)> seen_floor_under;
  // Optional: floor points (floor frame) the cameras see inside the obstacle's region: the
  // silhouette pulls the box over the region, and these say where the region is floor
  // (BoxFitOptions::seen_floor_refit). A point counts inside the footprint shrunk by
  // seen_floor_margin (m): seen_floor_under's margin, floor noise at the box's foot.
  std::vector<Eigen::Vector3d> seen_floor;
  double seen_floor_margin = 0.02;
};

struct BoxFitResult {
  bool ok = false;
  std::string reason;
  Box initial;              // from minAreaRect + percentile (floor frame)
  Box box;                  // the Ceres fit, size_x >= size_y (floor frame)
  double sigma_length = 0, sigma_width = 0, sigma_height = 0;  // 1-sigma (m), 0 when !covariance_ok
  bool covariance_ok = false;
  double sigma_length_cov = 0, sigma_width_cov = 0, sigma_height_cov = 0;  // the covariance part alone
  int points = 0, rays = 0, silhouette_points = 0, visible_faces = 0, iterations = 0;
  double silhouette_rms_px = 0;  // RMS distance of the mask outline to the fitted box's (px)
  double silhouette_scale_px = 0;  // its robust scale: median distance / 0.6745 (px)
  int restarts = 0;              // solves from the silhouette's box (restart_silhouette_px)
  bool diagonal = false;         // the start turned diagonal_start_deg gave the first fit
  bool diagonal_abandoned = false;  // its solve gave up early (diagonal_abandon_after)
  bool restarted = false;        // a restart gave the kept fit (false when the floor refit replaced it)
  bool floor_refit = false;      // the refit that keeps the seen floor out of its footprint was kept (seen_floor_refit)
  std::array<int, 2> floor_refit_under = {0, 0};  // seen floor under the fit before and after it (-1: diverged)
  // How far it moved the length and the width (m, in the order of sigma_length and
  // sigma_width); half of each is in its 1-sigma.
  std::array<double, 2> floor_refit_shift = {0, 0};
  int restarts_on_floor = 0;     // restarts not kept: more seen floor under them (seen_floor_under)
  double initial_cost = 0, final_cost = 0;
  double residual_scale = 0;  // robust (MAD) scale of the surface distances (m)
  int edge_targets = 0, edge_rounds = 0;  // image-edge samples in the final solve, rounds run
  double edge_rms_px = 0;                 // their robust scale (px) at the solution
  // The 1-sigma's parts (m): the fit's covariance is sigma_*_cov; then the floor, the
  // calibration and the systematic edge/disparity terms.
  double sigma_height_floor = 0, sigma_scale_rel = 0;
  double sigma_outline = 0;   // the unexplained outline's term (outline_sigma; m)
  double mean_depth = 0;      // of the obstacle points from the left camera (m)
  // Every solve, in the order run ("first", "diagonal", "restart", "floor_refit"): its
  // final cost, outline RMS (px) and box, kept or not (how unique the fit is).
  struct SolveRecord {
    std::string name;
    bool finite = false, abandoned = false;
    double final_cost = 0, silhouette_rms_px = 0;
    Box box;
  };
  std::vector<SolveRecord> solves;
  double ms = 0;
  nlohmann::json Figures() const;
};

// `obstacle`: the cluster (floor frame); `floor`: floor points (floor frame), whose
// rays near the box give the free-space term.
BoxFitResult FitBox(const std::vector<Eigen::Vector3d>& obstacle, const std::vector<Eigen::Vector3d>& floor,
                    const BoxFitContext& context, const BoxFitOptions& options);

}  // namespace stepover::pipeline
