#pragma once
// Image edges of a box model, for the box fit's edge term: the box's visible edges
// (those bordering a face that looks towards the camera) projected into both rectified
// views, sampled every few pixels, and for each sample the image edge nearest to it along
// the edge's normal (the strongest grey-level step within a few pixels, of the polarity
// most of that edge's samples agree on, located to a fraction of a pixel). The fit then
// moves the model's edges onto them: the sub-pixel edges a camera sees place the box more
// precisely than disparity next to a depth step can (block matching fattens the nearer
// surface by about half a window).
#include <array>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

namespace stepover::pipeline {

// Projects floor-frame points into one rectified view: camera = R^T x + origin (FloorFrame
// as in core/geometry.h, the origin shifted by the baseline for the right view), pinhole.
struct BoxView {
  Eigen::Matrix3d Rt = Eigen::Matrix3d::Identity();  // floor -> camera rotation (FloorFrame::R transposed)
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // FloorFrame::origin in this camera's frame
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // the camera's centre in the floor frame
  double fx = 1, fy = 1, cx = 0, cy = 0;
  int width = 0, height = 0;
  bool Project(const Eigen::Vector3d& x_floor, Eigen::Vector2d* px) const;
};

// Box parameters as the fit uses them: centre x, y (floor frame), yaw (rad), size x, y, z.
using BoxParams = std::array<double, 6>;

// The 8 corners (bottom 4 counter-clockwise from (-x, -y), then the top 4) and the 12
// edges as corner pairs.
std::array<Eigen::Vector3d, 8> BoxCorners(const BoxParams& p);
extern const int kBoxEdges[12][2];
// Edges bordering at least one face whose outward normal looks towards `center`.
std::vector<int> VisibleBoxEdges(const BoxParams& p, const Eigen::Vector3d& center);

struct EdgeTarget {
  int edge = 0;           // kBoxEdges index
  int view = 0;           // 0 left, 1 right
  Eigen::Vector2d px;     // the image edge found (px)
  double strength = 0;    // |gradient| there (grey levels / px)
};

struct EdgeSearchOptions {
  double search_px = 4.0;       // search along the normal this far each way (px)
  double sample_spacing_px = 3.0;
  double end_margin_frac = 0.12;  // no samples this close to an edge's ends (corners blur)
  int min_samples_per_edge = 4;   // shorter edges are skipped
  // A sample's edge must be at least this strong (grey levels per px) and this fraction
  // of the median strength along its model edge.
  double min_strength = 2.0;
  double min_relative_strength = 0.35;
  double smooth_sigma_px = 1.0;   // Gaussian pre-smoothing of the grey images
  void Check() const;
};

// Gradients of the smoothed grey image, computed once per image.
struct EdgeImage {
  cv::Mat gx, gy;  // CV_32F
  static EdgeImage From(const cv::Mat& bgr_or_grey, double smooth_sigma_px);
};

// The smoothed image's grey-level derivative at `at` (px, bilinear) along the unit
// direction `n` (grey levels per px; 0 outside the image).
double DirectionalDerivative(const EdgeImage& image, const Eigen::Vector2d& at, const Eigen::Vector2d& n);

struct EdgeSearchResult {
  std::vector<EdgeTarget> targets;
  int samples = 0, edges_used = 0;
  nlohmann::json Figures() const;
};

EdgeSearchResult FindEdgeTargets(const BoxParams& p, const std::array<BoxView, 2>& views,
                                 const std::array<const EdgeImage*, 2>& images, const EdgeSearchOptions& options);

}  // namespace stepover::pipeline
