#pragma once
// The robust method (issue 4), beside the paper's, stages numbered as they run (each
// pushes its StageReport into the Measurement, under the name in quotes):
//   1. "roi": every row where calib.yml's believed floor and an obstacle on it can
//      appear (geometric_roi), or the HSI segmentation's obstacle (the paper's stage 1)
//      widened to the floor around it; the segmentation runs either way, as a hint
//                                                       pipeline/paper/hsi_segmentation.h
//   2. "sgbm" (or "region_growing"): dense disparity over the ROI
//                                                       pipeline/stereo/sgbm_disparity.h
//   3. "point_cloud" (after the optional "refine_triangulation"): VoxelGrid, outlier
//      removal                                          point_cloud.h, refine_triangulation.h
//   4. "floor_fit": the floor plane fitted by RANSAC (camera height and pitch from the
//      images), or, where that fit is refused, calib.yml's as a prior the cloud's points
//      near it update                                    floor_fit.h, prior_floor.h
//   5. "cluster": the obstacle's points above the floor, nearest in the walking path
//      (geometry), and its region in the image: the segmentation's mask where it agrees
//      with them, else their own region grown through the image
//                                                       obstacle_cluster.h
//   6. "box_fit": a box fitted with a robust loss and the mask's outline, 1-sigma per
//      dimension                                        box_fit.h
//   7. "decision": on the upper bound (decision_sigmas, decision_sigmas_height)
//                                                       core/decision.h
// When the refined disparities leave no obstacle, the method runs again on SGBM's own
// (unrefined_fallback) and reports the first attempt as "refined_attempt".
// Same input, segmentation and output as the paper method. This header is PCL- and
// Ceres-free: those stay in the stages' .cc files.
#include <string>

#include "core/decision.h"
#include "core/geometry.h"
#include "pipeline/measurement.h"
#include "pipeline/paper/hsi_segmentation.h"
#include "pipeline/robust/box_fit.h"
#include "pipeline/robust/collapsed_depth.h"
#include "pipeline/robust/box_result.h"
#include "pipeline/robust/floor_fit.h"
#include "pipeline/robust/prior_floor.h"
#include "pipeline/robust/obstacle_cluster.h"
#include "pipeline/robust/photo_refine.h"
#include "pipeline/robust/point_cloud.h"
#include "pipeline/robust/refine_triangulation.h"
#include "pipeline/stereo/region_growing.h"
#include "pipeline/stereo/sgbm_disparity.h"
#include "pipeline/stereo_input.h"

namespace stepover::pipeline {

struct RobustOptions {
  // Region of interest: the HSI segmentation's obstacle (pipeline/paper/hsi_segmentation.h)
  // widened by roi_margin_frac of its size (at least roi_margin_px) on every side, so
  // that the floor around it is matched too; the whole image when segmentation is off
  // or finds nothing (the method then works from disparity alone).
  bool use_segmentation = true;
  HsiSegmentationOptions segmentation;
  // Geometry first (issue 12): with a floor in calib.yml, the ROI is every row from its
  // horizon (less horizon_margin_px) down, full width, whatever the segmentation says,
  // and SGBM searches the disparities an obstacle up to max_obstacle_height (m) standing
  // in view can have (at most max_disparity_frac of the width; pipeline/robust/
  // floor_model.h MatchingWindowOf). false, or no floor in calib.yml: the segmentation's
  // ROI below and sgbm.num_disparities.
  bool geometric_roi = true;
  double max_obstacle_height = 0.35;
  double max_disparity_frac = 0.35;
  int horizon_margin_px = 16;
  // The segmentation as a hint (geometric_roi): the obstacle is also the nearest
  // cluster above the floor in the walking path among all points (at least
  // unsegmented_min_points, unsegmented_min_height high), whose region is the hull of its
  // pixels grown through the image's above-floor pixels. The segmentation's mask, when
  // it found one that covers at least seg_min_cover of the geometric region (dilated by
  // 3 px), is the obstacle's region; the geometric region replaces it where nothing
  // stands above the floor inside it, where the box fitted to it leaves its outline
  // (seg_max_rms_px), and where there is no mask.
  // A region from geometry (region_source "geometry") places the box less well
  // than a segmentation's outline: its fit also takes the right view's outline (the
  // region's pixels moved by their disparities) and, when geometric_edges, the image
  // edges near the box's projected edges in both views (BoxFitOptions::edge_search_px).
  bool geometric_edges = true;
  EdgeSearchOptions edges;
  // The geometric cluster takes in the clusters (of the same size or larger, ObstacleCluster-
  // Options::min_cluster_points) whose footprints come this near (m): an untextured box's
  // disparities lie on its vertical edges alone (its horizontal ones are ambiguous along
  // the rows), one cluster per edge, up to a box's diagonal apart; while the merged
  // footprint stays within geometric_max_extent (m) on each floor axis.
  double geometric_merge_distance = 0.3;
  double geometric_max_extent = 0.45;
  // The geometric region bridges an untextured face (robust_method.cc BridgePlainFaces):
  // an above-floor component of at least bridge_min_points points, within
  // bridge_max_distance (m) of the geometric cluster, as high as bridge_min_top of its top,
  // spanning bridge_min_rows of the region's rows and sharing bridge_min_row_overlap of its
  // own with it, joins it when at most bridge_max_floor_frac of the pixels between them on
  // those rows have a disparity on the floor. < 0: off.
  // Off. With 0.05 and the settings below, chosen on the broad tune half (9 axis-runs
  // better by > 3 mm, 1 worse; without the top and row-span tests 13 better, 16 worse), the
  // default sweep had 8 better, 0 worse, and the test half 8 better, 3 worse (L p95 24.8 ->
  // 18.9 mm) but one unsafe decision: r266's plain box, its long face to the camera, whole
  // at last, its height 8 mm low at a sigma of 0.75 mm (results/accuracy.md). To be turned
  // on when the height's sigma knows a top placed by outline edges alone.
  double bridge_max_floor_frac = -1;
  int bridge_min_points = 20;
  double bridge_max_distance = 0.45;
  double bridge_min_row_overlap = 0.5;
  double bridge_min_rows = 0.25;  // its rows, at least this fraction of the region's
  double bridge_min_top = 0.5;   // its highest point, at least this fraction of the cluster's top
  // Clusters smaller than unsegmented_min_points merged too when at least this many
  // points (0 = none: on the tune half, merging pieces of 60+ points mended 11 runs, a
  // box's short edge, and broke 11, by 70-370 mm, noise near the box).
  int geometric_min_merge_points = 0;
  // A segmentation region whose fitted box leaves its outline further than this (RMS,
  // px) may not be a box's (good fits sit under 1-2 px; a mask with a shadow, 15-20 px;
  // a floor area, 35-210 px): the geometric region replaces it when the box fitted to
  // that leaves its own outline less than half as far.
  // Rejected: keeping the geometric fit also when image edges confirm it (>= 100 edge
  // samples, robust scale <= 0.5 px; its region's ragged outline keeps its own RMS high):
  // the tune half's three such pairs were 1-443 mm better, the default sweep's three
  // 27-30 mm worse. Also rejected: comparing the two fits by their outlines' robust scales
  // (BoxFitResult::silhouette_scale_px) instead of RMS: default 5 better, 0 worse; tune 1
  // better, 3 worse (r097 by 204 mm) and one more crossable box called not.
  double seg_max_rms_px = 15.0;
  double seg_min_cover = 0.3;
  // A segmentation whose nearest component covers less than seg_min_cover of the
  // geometric region may have chosen a speck of floor texture before the box. When the box
  // fitted to the geometric region then leaves its outline further than seg_max_rms_px
  // (a plain box's faces gave no disparity: the region is its outline's fragments), the
  // segmentation's component with the most pixels in that region, if it covers
  // seg_min_cover of it, is fitted too, and kept when it explains its outline at least
  // twice as well. Tune half: 4 axis-runs better by > 3 mm (r240 W 88 -> 0.1 mm), 2 worse
  // (r326, < 5 mm); taking the component without the fits' comparison: 6 better, 8 worse
  // (results/accuracy.md).
  bool seg_rechoose = true;
  // A segmentation whose obstacle holds more than this fraction of its own floor
  // reference patch is redone from a patch in a bottom corner (robust_method.cc RoiStage,
  // hsi_segmentation.h SegmentObstacleFreePatch). On the broad sweep's tune half 9 of 236
  // pairs held their patch (a box's shadow on it, or a floor whose every pixel differed
  // from it); 4 found a corner patch, and one run moved by > 3 mm: r359's length 14.6 ->
  // 1.7 mm. 0: off.
  double seg_max_patch_fraction = 0.5;
  double roi_margin_frac = 0.6;
  int roi_margin_px = 48;
  // The floor fit needs floor: the ROI also reaches down to the image's bottom row (the
  // floor between the robot and the obstacle) and is at least this fraction of the
  // image width, centred on the obstacle.
  bool roi_to_bottom = true;
  double roi_min_width_frac = 0.5;
  // With a segmentation, only pixels inside its mask dilated by this (px) can be
  // obstacle points: SGBM's foreground fattening (which the left-right check cannot
  // see, both views agree on it) spreads the box's disparity over the floor beside it.
  int mask_dilate_px = 2;
  // The free-space rays come from the pixels of a ring outside the mask, between these
  // dilations (px), cast to the fitted floor: rays that miss the box whatever the
  // disparity there says (the silhouette); without a mask, from the floor points.
  int ring_inner_px = 2;
  int ring_outer_px = 8;
  // With a segmentation, fit the box to the mask's outline too (BoxFitOptions::
  // silhouette_weight) instead of the ring's free-space rays: the edges the points
  // cannot place (the hidden faces, SGBM's fattened borders) are where the outline is.
  bool silhouette = true;
  // Also the right image's outline (pipeline/paper/hsi_segmentation.h SegmentRightFromLeft):
  // a second view of the far edges.
  bool silhouette_right = true;
  // When the refined disparities leave no obstacle (dim, noisy images: every window
  // flat), measure again from SGBM's own sub-pixel disparities.
  bool unrefined_fallback = true;
  // When the segmentation ran and found no obstacle, the disparity alone must show a
  // clearer one: a cluster of at least this many points, this high (m). Mismatches on a
  // textureless floor make small phantom clusters that a mask would have excluded.
  int unsegmented_min_points = 300;
  double unsegmented_min_height = 0.02;
  // Dense matcher: "sgbm" (cv::StereoSGBM + LR check), or "region_growing" (the paper's
  // matcher, pipeline/stereo/region_growing.h, seeded from the SGBM disparities on a grid).
  std::string matcher = "sgbm";
  // A disparity map to use instead of matching (CV_32F, inf = none; e.g. an external
  // matcher's, or the ground truth to measure the fit alone). Empty: match.
  cv::Mat precomputed_disparity;
  SgbmOptions sgbm;
  RegionGrowingOptions growing;
  int growing_seed_step = 8;  // px between region-growing seeds
  // Optional stage: Ceres reprojection refinement of the triangulation (measured).
  bool refine_triangulation = false;
  RefineTriangulationOptions refine;
  PointCloudOptions cloud;
  // The full frame's cloud (floor fit, geometric cluster) skips cloud's outlier removal:
  // RANSAC needs none, and the clusters filter their points above the floor instead
  // (ObstacleClusterOptions::outlier_mean_k = cloud.sor_mean_k), a few thousand points
  // rather than the frame's 10^5 (3 % removed there, at most of the stage's time). The
  // mask-gated cloud keeps it.
  bool outliers_above_floor_only = true;
  FloorFitOptions floor;
  // When the floor cannot be fitted: use calib.yml's floor_plane (if any) instead of
  // giving up.
  bool calib_floor_fallback = true;
  // ... updated by the cloud (prior_floor.h): the maximum a posteriori plane from the
  // points near the believed floor and its stated sigmas (those prior_sigmas reads); the
  // floor's height sigma under the box is then the posterior's (floor_source
  // "calib_updated"). false: calib.yml's floor as it stands (floor_source "calib").
  bool prior_floor_update = true;
  PriorFloorOptions prior_floor;
  // A fitted floor further from calib.yml's than this many of its sigmas (those it states,
  // camera_height_sigma and pitch_sigma/roll_sigma, else prior_height_sigma and
  // prior_tilt_sigma_deg; at least 1 cm, 1.5 deg) is refused (within FloorFitOptions'
  // fixed tolerances either way; 0 = those alone).
  double prior_sigmas = 4.0;
  ObstacleClusterOptions cluster;
  BoxFitOptions box;
  RobotSpec robot;
  // The floor's uncertainty in the height's sigma: calib.yml's floor, where calib.yml
  // states no sigmas (camera_height_sigma, pitch_sigma, roll_sigma), is believed to
  // these (m, deg); a fitted floor's cloud counts this many points as one observation.
  double prior_height_sigma = 0.005;
  double prior_tilt_sigma_deg = 0.5;
  double floor_correlated_points = 9.0;
  // The crossing decision plans for the obstacle's upper bound: its extent along the
  // walk plus decision_sigmas 1-sigma, its height plus decision_sigmas_height (where the
  // fit gives a sigma), so an underestimate within the method's own uncertainty does not
  // make the step too low or too short.
  // The height's errors have heavier tails than a Gaussian's. On the broad sweep's tune
  // half (234 detected runs), error / sigma fell below -2 / -3 / -3.5 / -4 / -4.5 in
  // 10 / 5 / 4 / 2 / 2 runs (a Gaussian: 5 / 0.3 / 0.05 / 0 / 0), the last two gross fits
  // (-11.4, -7.1 sigma) no margin covers: 4.5 covers every other, and calls none of its
  // 25 crossable boxes too high that 3 did not (6 either way; 5 sigma: 7). The extent's
  // margin stays at 3: 3.5 and 4 change nothing on tune (unsafe 2, 6 of 25 not crossable),
  // 5 calls one more crossable box not crossable there.
  // (Was 3 for both: with the method then, height + k sigma fell below the true height in
  // 12 / 8 / 5 / 5 / 3 tune runs at k = 2 / 2.5 / 3 / 3.5 / 4.)
  double decision_sigmas = 3.0;
  double decision_sigmas_height = 4.5;
  // Free space (box_result.h FreeSpaceAround): each extent's 1-sigma is at least the room
  // its two faces have before the box would hide floor both cameras see, divided by
  // free_space_sigmas (0: off). A pixel sees the floor when its point lies within
  // free_space_floor_tol (m) of the floor. On the broad sweep's tune half (against the
  // fit's sigma alone): unsafe decisions 4 -> 2, crossable boxes called not crossable
  // 6 -> 6 of 25, L / W 2-sigma coverage 82 / 81 -> 83 / 83 %. Counting a face whose floor
  // shows no disparity as open (unseen_room = max_room, min_seen 0.05) made it 0 unsafe
  // but 16 of 25.
  // The height's from the room over the top (free_space_height): H 2-sigma coverage
  // 91 -> 93 %, decisions unchanged.
  double free_space_sigmas = 3.0;
  bool free_space_height = true;  // the height's sigma too, from the room over the top
  double free_space_floor_tol = 0.015;
  FreeSpaceOptions free_space;
  // An extent neither of whose faces has floor beyond it that disparity shows (each
  // face's far floor seen below unseen_max_seen, FreeSpaceRoom::seen) is placed by the
  // box's own points and edges alone: its 1-sigma is combined in quadrature with
  // unseen_sigma_px pixels at the box's mean depth (box_result.h WidenUnseenExtents; 0:
  // off). On the broad tune half such extents were 41 % of the L / W axis-runs and had
  // 86 % 2-sigma coverage, against 96 % where both faces' floor is seen (94 % in between).
  // Chosen there over 1, 2, 3 and 4 px as the largest term that keeps the 1-sigma goal
  // (60-80 %): 1 px gives L / W 1-sigma 80 / 79 -> 80 / 80 %, 2-sigma 91 / 92 -> 91 / 93 %;
  // 2 px reached 92 / 95 % at 2 sigma but 82 / 82 % at 1 (and the CI draws' L 1-sigma
  // 0.83, over its bound); decisions unchanged at every value. Test half at 1 px: 2-sigma
  // 89 / 84 -> 90 / 85 %, 1-sigma 74 / 70 -> 76 / 72 %, decisions unchanged.
  double unseen_sigma_px = 1.0;
  double unseen_max_seen = 0.05;
  // A fitted length or width under collapsed_extent (m) is a fit collapsed onto one face:
  // the depth behind that face was not measured (its top and far side gave no points), so
  // the extent is unknown up to what the free space bounds. Its 1-sigma is then at least
  // free_space.max_room / free_space_sigmas unless the free space itself bounds it
  // (0: off). On the broad sweep's tune half: W 1 / 2-sigma coverage 72 / 83 -> 74 / 85 %,
  // decisions unchanged (its six collapsed fits were already called not crossable).
  // The other extent of a collapsed fit is unknown too unless the free space bounds it
  // (the fit took an edge or a fragment: of the tune half's four, three were 134-151 mm
  // off there with a 1-5 mm sigma): L 1 / 2-sigma 76 / 85 -> 77 / 86 % on tune, 67 / 81 ->
  // 70 / 84 % on test, decisions and measurements unchanged on both and on default.
  // 30 mm (was 5), below the broad sweep's thinnest box (40 mm): a fit of 5-30 mm took an
  // edge or a fragment. Every such fit was far off in its largest extent: 10 on the tune
  // half by 31-187 mm, 8 on the test half by 36-254 mm, 3 on the default sweep by 23-97
  // mm, mostly with a sigma of 1-10 mm. On tune, against 5 mm: L / W 2-sigma coverage
  // 86 / 86 -> 88 / 89 %, unsafe 2 -> 1 (r189: 44 x 30 mm fitted for 173 x 63), one more
  // crossable box called not (r075: 10 mm wide for 40); 10 and 20 mm gained less (W 87 %)
  // and kept both unsafe runs. Test: 84 / 80 -> 86 / 83 %, one more crossable box called
  // not (r266: 39 x 29 mm for 293 x 47); default: one (default_171: 37 x 21 for 60 x 40).
  double collapsed_extent = 0.03;
  // A fit collapsed onto one face has its depth from the images instead: the top's far
  // edge behind that face (collapsed_depth.h), the extent's 1-sigma from that edge's peak
  // (in quadrature with the face's). When the extended top's side edges do not show in
  // the images, its extents stand but their sigmas stay a collapsed fit's (unknown unless
  // the free space bounds them). Chosen on the broad tune half (min_strength 2 and
  // min_contrast 3 over 0.5 / 3, max_floor_fraction 0.5 over 0.3): 10 of its 16 collapsed
  // fits extended, 14 axis-runs better by > 3 mm (e.g. r448's width 178 -> 2 mm), none
  // worse; L / W p95 60 / 135 -> 40 / 73 mm, 2-sigma coverage 91 / 91 -> 91 / 92 %, one
  // crossable box no longer called not. Test half: 14 better, none worse, p95 89 / 115 ->
  // 75 / 75 mm, 2-sigma 88 / 85 -> 89 / 84 %, decisions unchanged. Default sweep: 3 better,
  // 1 worse (default_171: the far edge taken on a tile joint, length 23 -> 335 mm off,
  // unverified, so its 1-sigma stays 167 mm and it is not crossable). Rejected on tune: the
  // nearest peak of half the strongest instead of the strongest (r189's length 2 -> 113 mm).
  bool collapsed_from_edges = true;
  CollapsedDepthOptions collapsed_depth;
  // Then each side face of the box moves to where the images agree best with it
  // (photo_refine.h: the right image, sampled at the disparities the box and the floor
  // predict, against the left), where the move is significant. The box's points place a
  // face only where SGBM gave it disparity; a plain top or face gives none, and its
  // outline in both images is the evidence left. The sigmas stay the fit's (each with its
  // extent, where a face moved past the other extent and length and width swap).
  bool photo_refine = true;
  PhotoRefineOptions photo;
  // Floor under the fitted box (box_result.h CountFloorUnderBox): where at least
  // floor_under_min_points of the cloud's points inside the footprint shrunk by
  // floor_under_margin (m), and floor_under_min_fraction of them, lie within
  // free_space_floor_tol of the floor, the box stands on floor both cameras see: it is too
  // large, and its length's and width's 1-sigma are at least half of each (0 points: off).
  // Chosen on the broad tune half: margins of 1-3 cm, 200-400 points and fractions of
  // 0.2-0.5 all flag much the same fits; 1 cm with 100 points flags accurate ones too. There
  // 8 fits are flagged, 7 of them 25-632 mm off (one 6 mm): L / W 2-sigma coverage 88 / 89
  // -> 91 / 91 %, decisions unchanged. Test: 7 fits, all 15-634 mm off, 86 / 83 -> 88 /
  // 85 %; default: 3, each 38 mm off; no decision changed on either.
  double floor_under_margin = 0.02;
  int floor_under_min_points = 200;
  double floor_under_min_fraction = 0.2;
  // The same test counts the seen floor under a box in the box fit
  // (BoxFitContext::seen_floor_under; BoxFitOptions::restart_floor_veto, seen_floor_refit).
  // With a silhouette, the floor points the cameras see inside the obstacle's gate (its
  // region dilated by mask_dilate_px; within free_space_floor_tol of the floor) are the
  // refit's evidence (BoxFitContext::seen_floor), each costing its depth beyond
  // floor_under_margin inside the footprint. Broad tune half: 2 runs change, both better
  // (r227 L / W 572 / 279 -> 38 / 4 mm, r237 25 / 76 -> 2 / 11 mm); a margin of 1 cm gives
  // the same two (r227 L 55 mm), 3 cm fixes r237 alone.
  bool silhouette_seen_floor = true;
  // A fitted box with a side longer than this (m) is no obstacle a biped steps over or
  // around, but a fit that ran away (a floor-sized region): "no obstacle", with the reason.
  double max_box_size = 2.0;
  void Check() const;
};

// By-products for --debug and the tests.
struct RobustDetails {
  HsiSegmentationResult segmentation;
  HsiSegmentationResult segmentation_first;  // the default patch's, when one from a corner replaced it
  bool segmentation_repatched = false;
  HsiSegmentationResult segmentation_right;
  cv::Rect roi;
  int num_disparities = 0;          // SGBM's search range (px)
  bool roi_from_prior = false;      // the ROI and range came from calib.yml's floor (geometric_roi)
  SgbmResult sgbm;
  // A collapsed fit extended from the images whose top's side edges did not verify it
  // (collapsed_depth.h): its extents stand, their sigmas stay a collapsed fit's.
  bool collapsed_unverified = false;
  RefineTriangulationResult refine;
  PointCloudResult cloud;           // every point of the ROI (floor fit)
  PointCloudResult obstacle_cloud;  // the points inside the dilated mask (cluster), when a mask gates them
  cv::Mat obstacle_gate;            // CV_8U the gate used (empty: none)
  ObstacleClusterResult geometric_cluster;  // the nearest cluster among all points (geometric_roi)
  cv::Mat obstacle_region;          // CV_8U the obstacle's region (silhouette), empty: none
  cv::Mat geometric_region;         // CV_8U the geometric cluster's region (empty: none)
  std::string region_source;        // "segmentation" or "geometry"
  double seg_cover = 0;             // fraction of the geometric hull inside the dilated segmentation
  int bridged = 0;                  // components the geometric region bridged to (BridgePlainFaces)
  FloorFitResult floor;
  Plane floor_plane;                // the floor measured on: the fit's, or calib.yml's
  bool floor_from_calib = false;
  PriorFloorResult prior_floor;     // calib.yml's floor updated by the cloud (when floor_from_calib)
  FloorFrame frame;
  ObstacleClusterResult cluster;
  BoxFitResult box;
};

Measurement MeasureRobust(const StereoInput& input, const RobustOptions& options, RobustDetails* details = nullptr);

}  // namespace stepover::pipeline
