#pragma once
// Optional, measured stage (issue 4.6): the linear triangulation of every match
// (eqs. 9-12, pipeline/paper/triangulation.h TriangulateLinear) refined by Ceres,
// minimising the reprojection error in both images. Reports what the refinement
// changes (point shifts, reprojection RMS before/after). Ceres stays in the .cc.
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/calib.h"
#include "pipeline/robust/point_cloud.h"

namespace stepover::pipeline {

struct RefineTriangulationOptions {
  int max_iterations = 10;      // Ceres iterations (the problem is nearly linear)
  double huber_px = 1.0;        // Huber loss on the reprojection residual (px); 0 = plain least squares
  void Check() const;
};

struct RefineTriangulationResult {
  int points = 0;
  double rms_linear_px = 0;     // reprojection RMS of the linear triangulation (both images)
  double rms_refined_px = 0;    // after the Ceres refinement
  double mean_shift_mm = 0, max_shift_mm = 0;  // how far the refinement moved the points
  double linear_vs_closed_form_mm = 0;         // max |linear LS - closed-form disparity triangulation|
  double ms = 0;
  nlohmann::json Figures() const;
};

// Rewrites `points->xyz` with the refined triangulation of `points->uvd` (left pixel
// (u, v) <-> right pixel (u - d, v)) through calib's P1, P2.
RefineTriangulationResult RefineTriangulation(RawPoints* points, const StereoCalib& calib,
                                              const RefineTriangulationOptions& options);

}  // namespace stepover::pipeline
