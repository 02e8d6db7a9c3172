#pragma once
// `measure --debug DIR`: what each stage of the paper's method saw, as images and a
// point cloud a person can open.
#include <string>

#include "pipeline/paper/paper_method.h"

namespace stepover::pipeline {

// Writes into `dir` (created): mask_overlay.png (the mask on the left image, top-edge
// points in yellow), segmented_left.png / segmented_right.png (background black, as in
// the paper), matches_putative.png and matches_ransac.png (matches before and after
// the row constraint + RANSAC), disparity_color.png (dense disparity, colour map;
// black = none) and disparity.pfm, cloud.ply (the triangulated points, left camera frame,
// coloured from the left image).
void WritePaperDebug(const std::string& dir, const StereoInput& input, const PaperDetails& details);

// A colour map of a CV_32F disparity (inf = black), scaled to its finite range.
cv::Mat DisparityColorMap(const cv::Mat& disparity);

}  // namespace stepover::pipeline
