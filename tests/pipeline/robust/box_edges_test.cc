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

namespace stepover::pipeline {
namespace {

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
// LINE_AA fill grows a polygon by about 0.7 px.)
cv::Mat Paint(const BoxParams& p, const BoxView& view) {
  constexpr int kS = 8;
  cv::Mat img(480 * kS, 640 * kS, CV_8UC1, cv::Scalar(40));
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

}  // namespace
}  // namespace stepover::pipeline
