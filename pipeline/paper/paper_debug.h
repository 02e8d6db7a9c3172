#pragma once
// `measure --debug DIR` for the paper's method: what each stage saw, as images and a
// point cloud a person can open (the files both methods write: pipeline/debug_output.h).
#include <string>

#include "pipeline/paper/paper_method.h"

namespace stepover::pipeline {

// Writes into `dir` (created): overlay_left.png (the mask on the left image, its
// outline, the floor reference patch, the top-edge points in yellow), disparity_color.png
// and disparity.pfm (the region growing's dense disparity), cloud.ply (the triangulated
// points), and the paper's own: segmented_left.png / segmented_right.png (background
// black, as in the paper), matches_putative.png and matches_ransac.png (matches before
// and after the row constraint + RANSAC).
void WritePaperDebug(const std::string& dir, const StereoInput& input, const PaperDetails& details);

}  // namespace stepover::pipeline
