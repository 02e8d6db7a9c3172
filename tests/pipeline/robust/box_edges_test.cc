// The box fit's edge evidence on a synthetic image, no rendering: a box's visible faces
// painted in three grey levels (anti-aliased, sub-pixel vertices), then FindEdgeTargets
// from the true box and from one moved by 3 mm: the edges found lie on the true box's
// projected edges to a fraction of a pixel, wherever the model started.
#include <cmath>
#include <algorithm>
#include <cstdio>
#include <set>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/calib.h"
#include "core/geometry.h"
#include "pipeline/robust/box_edges.h"
#include "pipeline/robust/collapsed_depth.h"

namespace stepover::pipeline {
namespace {
namespace box_edges_test {

constexpr double kPi = 3.14159265358979323846;

struct Rig {
  StereoCalib calib = MakeParallelRig(640, 480, 600, 600, 319.5, 239.5, 0.06);
  FloorFrame frame;
  std::array<BoxView, 2> views;
  Rig() {
    // Camera 0.5 m above the floor, pitched 30 deg down.
    const double p = 30 * kPi / 180;
    Plane floor;
    floor.n = Eigen::Vector3d(0, -std::cos(p), -std::sin(p));
    floor.d = 0.5;
    frame = MakeFloorFrame(floor);
    for (int k = 0; k < 2; ++k) {
      BoxView& v = views[k];
      v.Rt = frame.R.transpose();
      v.origin = frame.origin;
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      if (k == 1) v.origin.x() -= calib.baseline(), c.x() = calib.baseline();
      v.center = frame.FromCamera(c);
      v.fx = v.fy = 600, v.cx = 319.5, v.cy = 239.5, v.width = 640, v.height = 480;
    }
  }
};

// The box's faces that look towards the view's camera (a convex solid's visible faces do
// not overlap), painted at 8x and area-averaged down: exact coverage to 1/16 px. (OpenCV's
// LINE_AA fill grows a polygon by about 0.7 px.) Over `floor` (640x480 grey) when given,
// else a plain grey 40.
cv::Mat Paint(const BoxParams& p, const BoxView& view, const cv::Mat& floor = cv::Mat()) {
  constexpr int kS = 8;
  cv::Mat img(480 * kS, 640 * kS, CV_8UC1, cv::Scalar(40));
  if (!floor.empty()) cv::resize(floor, img, img.size(), 0, 0, cv::INTER_NEAREST);
  const auto c = BoxCorners(p);
  const int faces[6][4] = {{0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}, {4, 5, 6, 7}, {0, 3, 2, 1}};
  const int grey[6] = {120, 160, 120, 160, 210, 0};
  for (int f = 0; f < 5; ++f) {
    const Eigen::Vector3d a = c[faces[f][0]], b = c[faces[f][1]], d = c[faces[f][3]];
    const Eigen::Vector3d n = (b - a).cross(d - a);
    const Eigen::Vector3d mid = (c[faces[f][0]] + c[faces[f][2]]) / 2;
    if ((view.center - mid).dot(n) <= 0) continue;
    std::vector<cv::Point> poly;
    for (int k = 0; k < 4; ++k) {
      Eigen::Vector2d px;
      EXPECT_TRUE(view.Project(c[faces[f][k]], &px));
      // Pixel centres at integers: pixel x spans [x - 0.5, x + 0.5], hi-res pixel i [i, i + 1] / kS - 0.5.
      poly.emplace_back(cvRound((px.x() + 0.5) * kS - 0.5), cvRound((px.y() + 0.5) * kS - 0.5));
    }
    cv::fillConvexPoly(img, poly, cv::Scalar(grey[f]), cv::LINE_8);
  }
  cv::Mat out;
  cv::resize(img, out, cv::Size(640, 480), 0, 0, cv::INTER_AREA);
  return out;
}

// Distance (px) from a point to the projection of the box's edge `e`.
double DistanceToEdge(const BoxParams& p, const BoxView& view, int e, const Eigen::Vector2d& q) {
  const auto c = BoxCorners(p);
  Eigen::Vector2d a, b;
  EXPECT_TRUE(view.Project(c[kBoxEdges[e][0]], &a) && view.Project(c[kBoxEdges[e][1]], &b));
  const Eigen::Vector2d t = (b - a).normalized();
  const Eigen::Vector2d r = q - a;
  return std::abs(r.x() * t.y() - r.y() * t.x());
}

TEST(BoxEdges, CornersAndVisibleEdges) {
  const BoxParams p = {0.8, 0.0, 0.0, 0.2, 0.1, 0.15};
  const auto c = BoxCorners(p);
  EXPECT_NEAR((c[1] - c[0]).norm(), 0.2, 1e-12);
  EXPECT_NEAR((c[3] - c[0]).norm(), 0.1, 1e-12);
  EXPECT_NEAR(c[4].z(), 0.15, 1e-12);
  EXPECT_NEAR(c[0].z(), 0.0, 1e-12);
  // Seen from ahead-left and above (-x, +y, high): the top, the -x and the +y faces.
  const std::vector<int> e = VisibleBoxEdges(p, Eigen::Vector3d(0.0, 0.3, 0.5));
  const std::set<int> got(e.begin(), e.end());
  // Edges of top (4..7), -x (3, 7, 8, 11) and +y (2, 6, 10, 11): 9 distinct.
  EXPECT_EQ(got, (std::set<int>{2, 3, 4, 5, 6, 7, 8, 10, 11}));
}

TEST(BoxEdges, FoundEdgesLieOnTheTrueBoxFromAMovedStart) {
  Rig rig;
  const BoxParams truth = {0.75, 0.02, 0.4, 0.18, 0.12, 0.10};
  const std::array<cv::Mat, 2> img = {Paint(truth, rig.views[0]), Paint(truth, rig.views[1])};
  const EdgeSearchOptions o;
  const std::array<EdgeImage, 2> ei = {EdgeImage::From(img[0], o.smooth_sigma_px),
                                       EdgeImage::From(img[1], o.smooth_sigma_px)};
  for (const BoxParams& start : {truth, BoxParams{0.753, 0.018, 0.41, 0.183, 0.117, 0.103}}) {
    const EdgeSearchResult r = FindEdgeTargets(start, rig.views, {&ei[0], &ei[1]}, o);
    ASSERT_GT(r.targets.size(), 60u);
    EXPECT_GE(r.edges_used, 10);  // about 6 silhouette and inner edges in each view
    std::vector<double> dists;
    int views[2] = {0, 0};
    for (const EdgeTarget& t : r.targets) {
      const double dist = DistanceToEdge(truth, rig.views[t.view], t.edge, t.px);
      dists.push_back(dist);
      ++views[t.view];
      EXPECT_GT(t.strength, o.min_strength);
    }
    // Nearly all on the true edge; a few near corners latch onto the neighbouring edge
    // (the fit's robust loss takes those).
    std::sort(dists.begin(), dists.end());
    const double median = dists[dists.size() / 2], p90 = dists[dists.size() * 9 / 10];
    std::printf("edge targets %zu: median %.3f px, p90 %.3f px, max %.2f px\n", dists.size(), median, p90, dists.back());
    EXPECT_LT(median, 0.1);
    EXPECT_LT(p90, 0.3);
    EXPECT_GT(views[0], 20);
    EXPECT_GT(views[1], 20);
  }
}

TEST(BoxEdges, PlainImageGivesNoTargets) {
  Rig rig;
  const cv::Mat plain(480, 640, CV_8UC1, cv::Scalar(90));
  const EdgeImage ei = EdgeImage::From(plain, 1.0);
  const EdgeSearchResult r =
      FindEdgeTargets({0.75, 0, 0, 0.2, 0.1, 0.1}, rig.views, {&ei, &ei}, EdgeSearchOptions{});
  EXPECT_TRUE(r.targets.empty());
}

// A floor textured in random 3 px blocks, grey 25-75 (640x480).
cv::Mat BlockFloor(uint64_t seed) {
  cv::Mat blocks(160, 214, CV_8UC1), floor;
  cv::RNG rng(seed);
  rng.fill(blocks, cv::RNG::UNIFORM, 25, 76);
  cv::resize(blocks, floor, cv::Size(640, 480), 0, 0, cv::INTER_NEAREST);
  return floor;
}

// A fit collapsed onto the face the camera sees (12 mm deep): the depth behind it comes
// from the top's far edge in both views, over a floor textured in random 3 px blocks
// (grey 25-75, the box's top 210) whose steps average out along the edge. Twice: the
// found depth under the face's length, and over it (size_x and size_y then swap).
TEST(CollapsedDepth, FarTopEdgeGivesTheDepthBehindTheSeenFace) {
  Rig rig;
  const cv::Mat floor = BlockFloor(7);
  for (const double depth : {0.12, 0.26}) {
    // Yawed 80 deg: a y face (size_y is the depth) looks at the camera.
    const double yaw = 80 * kPi / 180;
    const BoxParams truth = {0.8, 0.03, yaw, 0.20, depth, 0.10};
    const std::array<cv::Mat, 2> img = {Paint(truth, rig.views[0], floor), Paint(truth, rig.views[1], floor)};
    const std::array<EdgeImage, 2> ei = {EdgeImage::From(img[0], 1.0), EdgeImage::From(img[1], 1.0)};
    // The floor is seen (with disparity) wherever the box is not.
    const cv::Mat floor_seen = Paint(truth, rig.views[0], cv::Mat::zeros(480, 640, CV_8UC1)) == 0;
    const Eigen::Vector3d c(truth[0], truth[1], 0), uy(-std::sin(yaw), std::cos(yaw), 0);
    const double s = (rig.views[0].center - c).dot(uy) >= 0 ? 1 : -1;  // the face seen: +y
    const Eigen::Vector3d slab = c + s * (depth / 2 - 0.006) * uy;  // 12 mm behind the seen face
    Box fit;
    fit.cx = slab.x(), fit.cy = slab.y(), fit.yaw_deg = 80, fit.size_x = 0.20, fit.size_y = 0.012, fit.size_z = 0.10;
    const CollapsedDepthResult r =
        ExtendCollapsedBox(fit, 0.03, rig.views, {&ei[0], &ei[1]}, floor_seen / 255, CollapsedDepthOptions{});
    std::printf("depth %.3f: found %.4f +- %.4f (score %.1f, median %.2f, floor %.2f)\n", depth, r.extent, r.sigma,
                r.score, r.median_score, r.floor_fraction);
    ASSERT_TRUE(r.applied) << r.reason;
    EXPECT_EQ(r.axis, 1);
    EXPECT_NEAR(r.before, 0.012, 1e-12);
    EXPECT_NEAR(r.extent, depth, 0.002);
    EXPECT_GT(r.sigma, 0.0005);
    EXPECT_LT(r.sigma, 0.006);
    EXPECT_LE(std::abs(r.extent - depth), 3 * r.sigma);
    EXPECT_GT(r.score, 3 * r.median_score);
    EXPECT_LT(r.floor_fraction, 0.05);
    // Both of the top's side edges lie on the painted top's outline: verified.
    EXPECT_TRUE(r.verified);
    EXPECT_GT(std::min(r.side_scores[0], r.side_scores[1]), CollapsedDepthOptions{}.min_side_ratio * r.score);
    // The box: its centre where the truth's is, the face's extent and the height kept,
    // size_x the larger.
    EXPECT_NEAR(r.box.cx, truth[0], 0.002);
    EXPECT_NEAR(r.box.cy, truth[1], 0.002);
    EXPECT_NEAR(r.box.size_z, 0.10, 1e-12);
    EXPECT_NEAR(std::max(r.box.size_x, r.box.size_y), std::max(0.20, depth), 0.002);
    EXPECT_NEAR(std::min(r.box.size_x, r.box.size_y), std::min(0.20, depth), 0.002);
    EXPECT_GE(r.box.size_x, r.box.size_y);
    EXPECT_NEAR(r.box.yaw_deg, depth > 0.20 ? 170.0 : 80.0, 1e-9);
  }
}

// No top behind the face (the floor's texture alone, seen everywhere; its 3 px blocks
// line up with the far edge's rows, and without the floor check one of them is taken), a
// fit that is no slab, one that is an edge (both extents collapsed), and one out of view:
// the box is left as it was, with the reason.
TEST(CollapsedDepth, NoFarEdgeNoChange) {
  Rig rig;
  const cv::Mat floor = BlockFloor(11);
  const EdgeImage ei = EdgeImage::From(floor, 1.0);
  const cv::Mat seen(480, 640, CV_8UC1, cv::Scalar(1));
  Box fit;
  fit.cx = 0.8, fit.cy = 0.0, fit.yaw_deg = 80, fit.size_x = 0.20, fit.size_y = 0.012, fit.size_z = 0.10;
  CollapsedDepthOptions unchecked;
  unchecked.max_floor_fraction = 1;
  EXPECT_TRUE(ExtendCollapsedBox(fit, 0.03, rig.views, {&ei, &ei}, seen, unchecked).applied);
  const CollapsedDepthResult r = ExtendCollapsedBox(fit, 0.03, rig.views, {&ei, &ei}, seen, CollapsedDepthOptions{});
  EXPECT_FALSE(r.applied);
  EXPECT_NE(r.reason.find("no clear far edge"), std::string::npos) << r.reason;
  EXPECT_EQ(r.box.size_y, fit.size_y);
  EXPECT_EQ(r.box.cx, fit.cx);
  Box wide = fit;
  wide.size_y = 0.05;
  EXPECT_EQ(ExtendCollapsedBox(wide, 0.03, rig.views, {&ei, &ei}, seen, CollapsedDepthOptions{}).reason, "not collapsed");
  Box edge = fit;
  edge.size_x = 0.02;
  const CollapsedDepthResult e = ExtendCollapsedBox(edge, 0.03, rig.views, {&ei, &ei}, seen, CollapsedDepthOptions{});
  EXPECT_FALSE(e.applied);
  EXPECT_NE(e.reason.find("both extents collapsed"), std::string::npos) << e.reason;
  Box aside = fit;  // out of both views: no far edge to search
  aside.cy = 5.0;
  const CollapsedDepthResult a = ExtendCollapsedBox(aside, 0.03, rig.views, {&ei, &ei}, seen, CollapsedDepthOptions{});
  EXPECT_FALSE(a.applied);
  EXPECT_EQ(a.candidates, 0);
  EXPECT_NE(a.reason.find("leaves the images"), std::string::npos) << a.reason;
}

}  // namespace box_edges_test
}  // namespace
}  // namespace stepover::pipeline
