#pragma once
// The robust method (issue 4), beside the paper's, stages numbered as they run (each
// pushes its StageReport into the Measurement, under the name in quotes):
//   1. "roi": the HSI segmentation's obstacle (the paper's stage 1) widened to the
//      floor around it                                  pipeline/paper/hsi_segmentation.h
//   2. "sgbm" (or "region_growing"): dense disparity over the ROI
//                                                       pipeline/stereo/sgbm_disparity.h
//   3. "point_cloud" (after the optional "refine_triangulation"): VoxelGrid, outlier
//      removal                                          point_cloud.h, refine_triangulation.h
//   4. "floor_fit": the floor plane fitted by RANSAC (camera height and pitch from the
//      images), or calib.yml's                           floor_fit.h
//   5. "cluster": the obstacle's points above the floor  obstacle_cluster.h
//   6. "box_fit": a box fitted with a robust loss and the mask's outline, 1-sigma per
//      dimension                                        box_fit.h
//   7. "decision": on the upper bound (decision_sigmas)  core/decision.h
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
#include "pipeline/robust/floor_fit.h"
#include "pipeline/robust/obstacle_cluster.h"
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
  FloorFitOptions floor;
  // When the floor cannot be fitted: use calib.yml's floor_plane (if any) instead of
  // giving up.
  bool calib_floor_fallback = true;
  ObstacleClusterOptions cluster;
  BoxFitOptions box;
  RobotSpec robot;
  // The crossing decision plans for the obstacle's upper bound: its height and its
  // extent along the walk plus this many 1-sigma (where the fit gives a sigma), so an
  // underestimate within the method's own uncertainty does not make the step too low.
  double decision_sigmas = 2.0;
  void Check() const;
};

// By-products for --debug and the tests.
struct RobustDetails {
  HsiSegmentationResult segmentation;
  HsiSegmentationResult segmentation_right;
  cv::Rect roi;
  SgbmResult sgbm;
  RefineTriangulationResult refine;
  PointCloudResult cloud;           // every point of the ROI (floor fit)
  PointCloudResult obstacle_cloud;  // the points inside the dilated mask (cluster), when a mask gates them
  cv::Mat obstacle_gate;            // CV_8U the gate used (empty: none)
  FloorFitResult floor;
  Plane floor_plane;                // the floor measured on: the fit's, or calib.yml's
  bool floor_from_calib = false;
  FloorFrame frame;
  ObstacleClusterResult cluster;
  BoxFitResult box;
};

Measurement MeasureRobust(const StereoInput& input, const RobustOptions& options, RobustDetails* details = nullptr);

}  // namespace stepover::pipeline
