#pragma once
// What the robust and geometry methods share around the box fit: the evidence of the
// image (views, polygon outlines), and what a fitted box becomes (its mask, the
// Obstacle with its 1-sigma, the crossing decision on its upper bound).
#include <array>
#include <initializer_list>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/calib.h"
#include "core/decision.h"
#include "core/geometry.h"
#include "pipeline/measurement.h"
#include "pipeline/robust/box_edges.h"
#include "pipeline/robust/box_fit.h"

namespace stepover::pipeline {

bool AllFinite(std::initializer_list<double> values);

// Pixel points every `step` px along a closed polygon's edges.
std::vector<Eigen::Vector2d> SamplePolygon(const std::vector<cv::Point2f>& polygon, double step);

// The left (right = false) or right rectified view of the floor frame.
BoxView ViewOf(const FloorFrame& frame, const StereoCalib& calib, bool right, int width, int height);

// The convex hull, in the right image, of a region's pixels moved by their disparities
// (CV_32F, non-finite = none), sampled every 2 px; empty with fewer than 3 pixels.
std::vector<Eigen::Vector2d> RightHullOutline(const cv::Mat& region, const cv::Mat& disparity);

// The fitted box's silhouette in the left image (the convex hull of its projected
// corners); empty when a corner lies behind the camera.
cv::Mat BoxMask(const Box& box, const FloorFrame& frame, const StereoCalib& calib, cv::Size size);

// The obstacle the box describes: dimensions, footprint and distance along the walk
// (floor frame), and the fit's 1-sigma where its covariance is usable.
Obstacle ObstacleFromBox(const BoxFitResult& fit);

// How far each face of `box` (floor frame; the four sides and the top) can move outward
// before the box would hide floor both cameras see: a box is opaque, so a pixel that sees
// the floor bounds every box its ray crosses. An extent whose far face nothing bounds (hidden, its
// surroundings without disparity) is not known to the few mm its fitted outline suggests;
// issue 12's unsafe decisions were all such extents, under-estimated by 7-28 cm.
// Each pixel near the box is binned by the growth of each face at which the grown box
// would cross its ray to the floor; a face's room is the first band (band m wide) of at
// least min_pixels pixels in which the fraction that sees the floor (`label` 1) is at
// least min_free of the fraction that sees it from far_room to max_room (`seen`: how
// much disparity that floor has at all). One pixel seeing floor is not enough: SGBM
// carries the floor's disparity into a plain box top, and those pixels would bound the
// box to a fraction of its extent. Where less than min_seen of the far floor is seen,
// the floor tells nothing: unseen_room. A face with fewer than min_far_pixels far pixels
// (the image ends) takes the far floor of every face.
struct FreeSpaceOptions {
  double stop = 0.01;      // a ray stops this short of the floor (m): the floor's depth noise
  double band = 0.005;     // m
  int min_pixels = 20;
  double min_free = 0.5;
  double far_room = 0.2;   // m
  double min_seen = 0.3;
  int min_far_pixels = 2000;
  double unseen_room = 0.0;  // m: the room where the floor tells nothing
  double max_room = 0.5;   // m: the room when no band is free
  void Check() const;
};
constexpr int kFreeSpaceFaces = 5;
struct FreeSpaceRoom {
  // Faces +x, -x, +y, -y of the box's own axes, then the top (m).
  std::array<double, kFreeSpaceFaces> room = {0, 0, 0, 0, 0};
  std::array<double, kFreeSpaceFaces> seen = {0, 0, 0, 0, 0};  // the far floor's fraction that is seen
  double along_x() const { return room[0] + room[1]; }  // along size_x
  double along_y() const { return room[2] + room[3]; }
  double above() const { return room[4]; }               // over the top
  // Both faces across size_x (size_y) show at least `min_seen` of their far floor: the
  // room bounds that extent.
  bool bounds_x(double min_seen) const { return seen[0] >= min_seen && seen[1] >= min_seen; }
  bool bounds_y(double min_seen) const { return seen[2] >= min_seen && seen[3] >= min_seen; }
};
// `label` (CV_8U, the left image's size): 1 where the pixel's point lies on the floor,
// anything else where it does not or it has none; `frame` and the left camera's
// pinhole (fx, fy, cx, cy) place each pixel's ray in the floor frame.
// `baseline` (m) places the right camera: a pixel tells only about growths at which the
// right camera still sees its floor.
FreeSpaceRoom FreeSpaceAround(const Box& box, const cv::Mat& label, const FloorFrame& frame, double fx, double fy,
                              double cx, double cy, double baseline, const FreeSpaceOptions& options);

// The free space as a bound on the obstacle's 1-sigma: each extent's at least the room
// its two faces leave divided by `sigmas` (the height's from the room over the top, with
// `height`). A length or width under `collapsed_extent` (m) is a fit collapsed onto one
// face; unless the floor beside both of its faces bounds it (FreeSpaceRoom::bounds_x / y
// at options.min_seen), it is unknown up to options.max_room: its 1-sigma at least
// max_room / sigmas; and so is the other extent, unless its own faces' floor bounds it
// (a collapsed fit did not find the box). `x_is_length`: the box's size_x is the
// obstacle's length. Returns the figures: room, seen, the sigmas before, which extents
// collapsed.
// `collapsed_anyway`: the fit collapsed, though its extents no longer say so (an
// extension from the images that their edges did not verify, collapsed_depth.h).
nlohmann::json BoundSigmasByFreeSpace(const FreeSpaceRoom& room, bool x_is_length, double sigmas, bool height,
                                      double collapsed_extent, const FreeSpaceOptions& options, Obstacle* ob,
                                      bool collapsed_anyway = false);

// An extent neither of whose two faces has floor beyond it that disparity shows (each
// face's far floor seen, FreeSpaceRoom::seen, below `max_seen`): nothing but the box's own
// points and edges places those faces, and where the floor around a box has no disparity
// its outline's points thin out too. Its 1-sigma is combined in quadrature with `sigma`
// (m; the caller gives sigma_px pixels at the box's depth). Returns the figures: which
// extents were unseen, the term.
nlohmann::json WidenUnseenExtents(const FreeSpaceRoom& room, bool x_is_length, double max_seen, double sigma,
                                  Obstacle* ob);

// Floor seen under the fitted box: no point of a solid box's footprint can be seen, so
// floor points there (seen by both cameras: they have disparity) say the fitted footprint
// is too large. Counted over `points` (floor frame, m) inside the footprint shrunk by
// `margin` on every side (m; the faces' own points and their noise stay out): `inside`
// points in all, `floor` of them within `floor_tol` of the floor.
struct FloorUnderBox {
  int inside = 0, floor = 0;
};
FloorUnderBox CountFloorUnderBox(const Box& box, const std::vector<Eigen::Vector3d>& points, double margin,
                                 double floor_tol);

// Whether a box stands on floor the cameras see: at least `min_points` of the points inside
// its shrunk footprint, and at least `min_fraction` of them, lie on the floor.
bool FloorUnderBoxTooLarge(const FloorUnderBox& under, int min_points, double min_fraction);

// The fitted box stands on floor the cameras see when at least `min_points` of the points
// inside its shrunk footprint, and at least `min_fraction` of them, lie on the floor: it
// is too large by an unknown amount, which its own extents bound; each of the length's
// and width's 1-sigma is then at least half its extent. Returns the figures (the counts,
// whether it applied, the sigmas before).
nlohmann::json BoundSigmasByFloorUnderBox(const FloorUnderBox& under, int min_points, double min_fraction,
                                          Obstacle* ob);

// The crossing decision on the obstacle's upper bound: its extent along the walk plus
// `sigmas` times its 1-sigma, its height plus `height_sigmas` times its own (where they
// have one); the "decision" stage.
StageReport DecideOnUpperBound(const RobotSpec& robot, double sigmas, double height_sigmas, Obstacle* ob);

}  // namespace stepover::pipeline
