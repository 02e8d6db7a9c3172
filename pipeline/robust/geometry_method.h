#pragma once
// The geometry method, an experimental third method beside the paper's and the robust
// one: it measures by geometry alone, never colour (issue 12's "geometry first"). With
// exact disparities it measures every dimension to a fraction of a millimetre; with
// SGBM's on weakly textured floors and faces it does not yet (see the closing note of
// issue 12), so it is not in the default sweep. Stages, numbered as they run (each pushes its StageReport into the Measurement under the name
// in quotes):
//   1. "disparity": dense SGBM disparity over the part of the image below the horizon,
//      its range bounded by the floor prior and the tallest obstacle it measures
//                                                       pipeline/stereo/sgbm_disparity.h
//   2. "floor": the floor from the full-frame disparities, with calib.yml's floor as a
//      Gaussian prior (a belief with error, not the answer); PCL's RANSAC on the cloud
//      when there is no prior or the prior finds no floor      floor_model.h, floor_fit.h
//   3. "obstacle": what stands above the floor, the region in the walking path nearest
//      the robot, and its convex hull                   obstacle_mask.h
//   4. "point_cloud": the region's points, VoxelGrid and outlier removal (PCL)
//                                                       point_cloud.h
//   5. "box_fit": a box (Ceres) fitted to the points and to the silhouette, then moved
//      onto the image edges of both views; 1-sigma per dimension from the fit's
//      covariance and the error sources it does not see (the floor, the calibration,
//      edge localisation)                               box_fit.h, box_edges.h
//   6. "decision": on the upper bound (decision_sigmas)  core/decision.h
// Colour plays no part: a shadow or a floor texture lies on the floor and never enters
// the obstacle. This header is PCL- and Ceres-free: those stay in the stages' .cc files.
#include <string>

#include "core/decision.h"
#include "core/geometry.h"
#include "pipeline/measurement.h"
#include "pipeline/robust/box_edges.h"
#include "pipeline/robust/box_fit.h"
#include "pipeline/robust/floor_fit.h"
#include "pipeline/robust/floor_model.h"
#include "pipeline/robust/obstacle_mask.h"
#include "pipeline/robust/point_cloud.h"
#include "pipeline/stereo/sgbm_disparity.h"
#include "pipeline/stereo_input.h"

namespace stepover::pipeline {

struct GeometryOptions {
  GeometryOptions();
  // A disparity map to use instead of matching (CV_32F, inf = none; e.g. an external
  // matcher's, or the ground truth to measure the rest alone). Empty: match.
  cv::Mat precomputed_disparity;
  SgbmOptions sgbm;
  // The search range: from the floor prior's disparity at the image's bottom row, for
  // obstacles up to max_obstacle_height (m) standing at least min_distance (m) ahead;
  // capped at max_disparity_frac of the image width. Without a prior: the cap.
  double max_obstacle_height = 0.35;
  double max_disparity_frac = 0.35;
  // Only rows below the horizon (less this margin, px) are matched: above it nothing
  // stands on the floor within reach that is not taller than the camera.
  int horizon_margin_px = 16;
  // The prior's own uncertainty when calib.yml does not state it (camera_height_sigma,
  // pitch_sigma, roll_sigma): a robot's kinematics to about 5 mm and 0.5 deg.
  FloorPriorSigmas prior;
  FloorMapOptions floor_map;
  int floor_sample_step = 4;  // disparities sampled every this many px for the floor
  FloorFitOptions ransac;     // the fallback without a usable prior (PCL)
  ObstacleMaskOptions obstacle;
  PointCloudOptions cloud;
  BoxFitOptions box;
  EdgeSearchOptions edges;
  RobotSpec robot;
  // The crossing decision plans for the obstacle's upper bound: its height and its
  // extent along the walk plus this many 1-sigma, so that an underestimate within the
  // method's own uncertainty does not make the step too low or too short.
  double decision_sigmas = 3.0;
  void Check() const;
};

// By-products for --debug and the tests.
struct GeometryDetails {
  SgbmResult sgbm;
  int rows_matched_from = 0;  // first image row matched (the horizon)
  FloorModel floor_prior;
  bool has_prior = false;
  FloorMapResult floor_map;
  FloorFitResult ransac;      // when the fallback ran
  std::string floor_source;   // "fitted", "prior", "ransac"
  FloorModel floor;           // the floor measured on
  FloorFrame frame;
  ObstacleMaskResult obstacle;
  PointCloudResult cloud;     // the obstacle's points (left camera frame)
  BoxFitResult box;
};

Measurement MeasureGeometry(const StereoInput& input, const GeometryOptions& options, GeometryDetails* details = nullptr);

}  // namespace stepover::pipeline
