// The free space around a fitted box (box_result.h FreeSpaceAround), no rendering: the
// pixels that see the floor past a true box, labelled by casting each pixel's ray
// against that box; fitted boxes that are too short on one face, or right, or seen over
// a floor without any disparity.
#include <cmath>

#include <gtest/gtest.h>

#include "core/calib.h"
#include "core/geometry.h"
#include "pipeline/robust/box_result.h"
#include "pipeline/robust/robust_method.h"

namespace stepover::pipeline {
namespace {
namespace free_space_test {

constexpr double kPi = 3.14159265358979323846;
constexpr double kF = 600, kCx = 319.5, kCy = 239.5, kB = 0.06;

FloorFrame Frame() {  // the camera 0.5 m above the floor, pitched 30 deg down
  const double p = 30 * kPi / 180;
  Plane floor;
  floor.n = Eigen::Vector3d(0, -std::cos(p), -std::sin(p));
  floor.d = 0.5;
  return MakeFloorFrame(floor);
}

// Length of the ray camera -> end inside the upright box (slab test in its own axes).
bool RayHitsBox(const Box& b, const Eigen::Vector3d& o, const Eigen::Vector3d& e) {
  const double yaw = b.yaw_deg * kPi / 180, c = std::cos(yaw), s = std::sin(yaw);
  auto local = [&](const Eigen::Vector3d& x) {
    const double dx = x.x() - b.cx, dy = x.y() - b.cy;
    return Eigen::Vector3d(c * dx + s * dy, -s * dx + c * dy, x.z());
  };
  const Eigen::Vector3d lo(-b.size_x / 2, -b.size_y / 2, 0), hi(b.size_x / 2, b.size_y / 2, b.size_z);
  const Eigen::Vector3d a = local(o), d = local(e) - a;
  double t0 = 0, t1 = 1;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-12) {
      if (a[i] < lo[i] || a[i] > hi[i]) return false;
      continue;
    }
    double ta = (lo[i] - a[i]) / d[i], tb = (hi[i] - a[i]) / d[i];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta), t1 = std::min(t1, tb);
  }
  return t1 > t0;
}

// 1 where a pixel sees the floor past `truth`, within `keep` of every `keep_every`-th row
// (a sparse floor: all rows when 1; none when 0).
cv::Mat FloorSeenPast(const Box& truth, const FloorFrame& frame, int keep_every) {
  cv::Mat label(480, 640, CV_8U, cv::Scalar(0));
  if (keep_every == 0) return label;
  const Eigen::Vector3d cam = frame.FromCamera(Eigen::Vector3d::Zero());
  for (int v = 0; v < label.rows; v += keep_every)
    for (int u = 0; u < label.cols; ++u) {
      const Eigen::Vector3d dir = frame.R * Eigen::Vector3d((u - kCx) / kF, (v - kCy) / kF, 1.0);
      if (!(dir.z() < 0)) continue;
      const Eigen::Vector3d floor_point = cam + dir * (-cam.z() / dir.z());
      if (!RayHitsBox(truth, cam, floor_point)) label.at<uchar>(v, u) = 1;
    }
  return label;
}

Box TrueBox() {
  Box b;
  b.cx = 0.7, b.cy = 0.05, b.yaw_deg = 20;
  b.size_x = 0.20, b.size_y = 0.16, b.size_z = 0.08;
  return b;
}

TEST(FreeSpace, RightBoxHasNoRoom) {
  const FloorFrame frame = Frame();
  const Box truth = TrueBox();
  const FreeSpaceRoom r = FreeSpaceAround(truth, FloorSeenPast(truth, frame, 1), frame, kF, kF, kCx, kCy, kB, {});
  for (int k = 0; k < kFreeSpaceFaces; ++k) EXPECT_LE(r.room[k], 0.01) << "face " << k;
}

// A fit 4 cm too low: the floor behind the box is seen only over the true top. (Its
// sides have room too: what hides the floor might be a longer box as well as a taller.)
TEST(FreeSpace, LowTopHasTheRoomToTheTrueTop) {
  const FloorFrame frame = Frame();
  const Box truth = TrueBox();
  Box fit = truth;
  fit.size_z -= 0.04;
  const FreeSpaceRoom r = FreeSpaceAround(fit, FloorSeenPast(truth, frame, 1), frame, kF, kF, kCx, kCy, kB, {});
  EXPECT_NEAR(r.above(), 0.04, 0.011);
}

// A fit collapsed onto the box's front: the hidden part behind it shows no floor, so
// the far face has the room up to the true face, and no more.
TEST(FreeSpace, CollapsedFitHasTheRoomToTheTrueFace) {
  const FloorFrame frame = Frame();
  const Box truth = TrueBox();
  const cv::Mat label = FloorSeenPast(truth, frame, 1);
  for (int face = 0; face < 4; ++face) {
    // Shrink the true box by 12 cm on one face (keeping the other three in place).
    Box fit = truth;
    const double yaw = truth.yaw_deg * kPi / 180, cut = 0.12;
    const Eigen::Vector2d ax(std::cos(yaw), std::sin(yaw)), ay(-std::sin(yaw), std::cos(yaw));
    const Eigen::Vector2d n = face == 0 ? ax : face == 1 ? -ax : face == 2 ? ay : -ay;
    (face < 2 ? fit.size_x : fit.size_y) -= cut;
    fit.cx -= n.x() * cut / 2, fit.cy -= n.y() * cut / 2;
    const FreeSpaceRoom r = FreeSpaceAround(fit, label, frame, kF, kF, kCx, kCy, kB, {});
    EXPECT_NEAR(r.room[face], cut, 0.011) << "face " << face;
    for (int k = 0; k < 4; ++k)
      if (k != face && k < 4) {
        EXPECT_LE(r.room[k], 0.01) << "face " << face << ", other face " << k;
      }
  }
}

// Floor seen on every 4th row only is still seen: a band is free when it shows as much
// floor as the far floor does. No floor seen at all tells nothing: every face takes
// unseen_room.
TEST(FreeSpace, SparseFloorStillBoundsAndNoFloorTellsNothing) {
  const FloorFrame frame = Frame();
  const Box truth = TrueBox();
  FreeSpaceOptions o;
  o.unseen_room = 0.3;
  const FreeSpaceRoom none = FreeSpaceAround(truth, FloorSeenPast(truth, frame, 0), frame, kF, kF, kCx, kCy, kB, o);
  for (int k = 0; k < kFreeSpaceFaces; ++k) EXPECT_DOUBLE_EQ(none.room[k], 0.3);
  EXPECT_DOUBLE_EQ(none.along_x(), 0.6);
  o.min_seen = 0.1;
  const cv::Mat sparse = FloorSeenPast(truth, frame, 4);
  const FreeSpaceRoom right = FreeSpaceAround(truth, sparse, frame, kF, kF, kCx, kCy, kB, o);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(right.seen[k], 0.25, 0.05) << "face " << k;
    EXPECT_LE(right.room[k], 0.01) << "face " << k;
  }
  Box fit = truth;  // 10 cm short on +x
  fit.size_x -= 0.10;
  const double yaw = truth.yaw_deg * kPi / 180;
  fit.cx -= std::cos(yaw) * 0.05, fit.cy -= std::sin(yaw) * 0.05;
  EXPECT_NEAR(FreeSpaceAround(fit, sparse, frame, kF, kF, kCx, kCy, kB, o).room[0], 0.10, 0.011);
}

// The room as a bound on the sigmas, then the decision on the upper bound. A fit 1 mm
// wide has collapsed onto one face: where the floor beside that extent's faces shows no
// disparity, the width is unknown up to max_room and the box is not crossable, and so is
// the length unless its own faces' floor bounds it; where the floor bounds the width, the
// room does; an extent of real size keeps the room's bound alone.
TEST(FreeSpace, CollapsedExtentIsUnknownUnlessTheFloorBoundsIt) {
  FreeSpaceOptions fo;  // max_room 0.5 m, min_seen 0.3
  Obstacle collapsed;
  collapsed.length = 0.20, collapsed.width = 0.001, collapsed.height = 0.10;
  collapsed.sigma_length = 0.002, collapsed.sigma_width = 0.001, collapsed.sigma_height = 0.001;
  collapsed.extent_along_walk = 0.001;
  FreeSpaceRoom unseen;  // no face's far floor shows disparity
  unseen.seen = {0.9, 0.9, 0.05, 0.05, 0.9};
  Obstacle ob = collapsed;
  const nlohmann::json fig = BoundSigmasByFreeSpace(unseen, /*x_is_length=*/true, 3.0, true, 0.005, fo, &ob);
  EXPECT_DOUBLE_EQ(*ob.sigma_width, 0.5 / 3.0);
  EXPECT_DOUBLE_EQ(*ob.sigma_length, 0.002);
  EXPECT_EQ(fig.at("collapsed"), nlohmann::json({false, true}));
  RobotSpec robot;
  DecideOnUpperBound(robot, 3.0, 3.0, &ob);
  EXPECT_FALSE(ob.decision.crossable);
  Obstacle right = collapsed;  // the same fit, sure of itself: crossable
  DecideOnUpperBound(robot, 3.0, 3.0, &right);
  EXPECT_TRUE(right.decision.crossable);

  // Where no face's floor is seen, the collapse leaves the length unknown too: a fit that
  // took one face's fragment or one edge did not find the box's other extent either.
  FreeSpaceRoom nothing;
  nothing.seen = {0.05, 0.05, 0.05, 0.05, 0.9};
  ob = collapsed;
  BoundSigmasByFreeSpace(nothing, true, 3.0, true, 0.005, fo, &ob);
  EXPECT_DOUBLE_EQ(*ob.sigma_width, 0.5 / 3.0);
  EXPECT_DOUBLE_EQ(*ob.sigma_length, 0.5 / 3.0);
  ob = collapsed;  // a length of real size with a width measured: nothing changes
  ob.width = 0.05;
  BoundSigmasByFreeSpace(nothing, true, 3.0, true, 0.005, fo, &ob);
  EXPECT_DOUBLE_EQ(*ob.sigma_length, 0.002);

  FreeSpaceRoom seen = unseen;  // the floor beside both y faces is seen: 4 cm of room in all
  seen.seen = {0.9, 0.9, 0.8, 0.7, 0.9};
  seen.room = {0, 0, 0.03, 0.01, 0};
  ob = collapsed;
  BoundSigmasByFreeSpace(seen, true, 3.0, true, 0.005, fo, &ob);
  EXPECT_DOUBLE_EQ(*ob.sigma_width, 0.04 / 3.0);

  ob = collapsed;  // 5 cm wide: measured, whatever the floor shows
  ob.width = 0.05;
  BoundSigmasByFreeSpace(unseen, true, 3.0, true, 0.005, fo, &ob);
  EXPECT_DOUBLE_EQ(*ob.sigma_width, 0.001);
  ob = collapsed;  // the same with the box's axes swapped: size_y is the length
  BoundSigmasByFreeSpace(unseen, /*x_is_length=*/false, 3.0, true, 0.005, fo, &ob);
  EXPECT_DOUBLE_EQ(*ob.sigma_width, 0.001);  // along x, whose faces' floor is seen
}

// An extension of a collapsed fit that the images did not verify (collapsed_depth.h):
// its extents are of real size, yet both stay unknown where no face's floor bounds them,
// and the box is not crossable; the same extents, verified, keep their sigmas.
TEST(FreeSpace, UnverifiedExtensionStaysCollapsed) {
  FreeSpaceOptions fo;
  FreeSpaceRoom nothing;  // no face's far floor shows disparity
  nothing.seen = {0.05, 0.05, 0.05, 0.05, 0.9};
  Obstacle extended;
  extended.length = 0.20, extended.width = 0.12, extended.height = 0.10, extended.extent_along_walk = 0.12;
  extended.sigma_length = 0.002, extended.sigma_width = 0.004, extended.sigma_height = 0.001;
  RobotSpec robot;
  Obstacle ob = extended;
  const nlohmann::json fig = BoundSigmasByFreeSpace(nothing, true, 3.0, true, 0.03, fo, &ob, /*collapsed_anyway=*/true);
  EXPECT_DOUBLE_EQ(*ob.sigma_length, fo.max_room / 3.0);
  EXPECT_DOUBLE_EQ(*ob.sigma_width, fo.max_room / 3.0);
  EXPECT_EQ(fig.at("collapsed"), nlohmann::json({false, false}));
  EXPECT_EQ(fig.at("collapsed_unverified"), true);
  DecideOnUpperBound(robot, 3.0, 3.0, &ob);
  EXPECT_FALSE(ob.decision.crossable);
  ob = extended;
  const nlohmann::json verified = BoundSigmasByFreeSpace(nothing, true, 3.0, true, 0.03, fo, &ob);
  EXPECT_DOUBLE_EQ(*ob.sigma_length, 0.002);
  EXPECT_DOUBLE_EQ(*ob.sigma_width, 0.004);
  EXPECT_FALSE(verified.contains("collapsed_unverified"));
}

// The robust method's own threshold: a fitted extent of 5-30 mm took an edge or a
// fragment of the box (thinner than any box it measures), so it is unknown too, and so
// is the other extent; 30 mm and more is measured.
TEST(FreeSpace, DefaultCollapseThresholdIsThirtyMillimetres) {
  const RobustOptions ro;
  FreeSpaceOptions fo = ro.free_space;
  FreeSpaceRoom nothing;  // no face's far floor shows disparity
  nothing.seen = {0.05, 0.05, 0.05, 0.05, 0.9};
  for (const double width : {0.006, 0.029, 0.031}) {
    Obstacle ob;
    ob.length = 0.20, ob.width = width, ob.height = 0.10, ob.extent_along_walk = width;
    ob.sigma_length = 0.002, ob.sigma_width = 0.001, ob.sigma_height = 0.001;
    const nlohmann::json fig =
        BoundSigmasByFreeSpace(nothing, true, ro.free_space_sigmas, true, ro.collapsed_extent, fo, &ob);
    const bool collapsed = width < 0.03;
    EXPECT_EQ(fig.at("collapsed"), nlohmann::json({false, collapsed})) << width;
    EXPECT_DOUBLE_EQ(*ob.sigma_width, collapsed ? fo.max_room / ro.free_space_sigmas : 0.001) << width;
    EXPECT_DOUBLE_EQ(*ob.sigma_length, collapsed ? fo.max_room / ro.free_space_sigmas : 0.002) << width;
    DecideOnUpperBound(ro.robot, ro.decision_sigmas, ro.decision_sigmas_height, &ob);
    EXPECT_EQ(ob.decision.crossable, !collapsed) << width;
  }
}

// Floor under a fitted box: points inside its footprint shrunk by the margin, and those on
// the floor. A box 0.2 x 0.1 m, yawed 30 deg: a grid of floor points over 0.6 x 0.6 m and
// the box's own points (its top and its faces, up to 1 cm inside) count only inside.
TEST(FreeSpace, FloorUnderTheBoxIsCountedInsideTheShrunkFootprint) {
  Box box;
  box.cx = 1.0, box.cy = 0.1, box.yaw_deg = 30;
  box.size_x = 0.20, box.size_y = 0.10, box.size_z = 0.10;
  const double yaw = 30 * kPi / 180;
  const Eigen::Vector2d ax(std::cos(yaw), std::sin(yaw)), ay(-std::sin(yaw), std::cos(yaw));
  std::vector<Eigen::Vector3d> floor, own;
  int want_floor = 0, want_top = 0;
  for (int i = 0; i < 120; ++i)  // cell centres, none on a boundary
    for (int j = 0; j < 120; ++j) {
      const double u = -0.3 + 0.005 * (i + 0.5), v = -0.3 + 0.005 * (j + 0.5);
      const Eigen::Vector2d xy = Eigen::Vector2d(1.0, 0.1) + u * ax + v * ay;
      floor.emplace_back(xy.x(), xy.y(), 0.002);
      want_floor += std::abs(u) < 0.08 && std::abs(v) < 0.03;
      if (std::abs(u) <= 0.1 && std::abs(v) <= 0.05) {
        own.emplace_back(xy.x(), xy.y(), 0.10);  // the top
        want_top += std::abs(u) < 0.08 && std::abs(v) < 0.03;
        if (std::abs(u) > 0.09 || std::abs(v) > 0.04) own.emplace_back(xy.x(), xy.y(), 0.05);  // a face
      }
    }
  const FloorUnderBox top = CountFloorUnderBox(box, own, 0.02, 0.015);
  EXPECT_EQ(top.floor, 0);
  EXPECT_EQ(top.inside, want_top);
  std::vector<Eigen::Vector3d> all = own;
  all.insert(all.end(), floor.begin(), floor.end());
  const FloorUnderBox seen = CountFloorUnderBox(box, all, 0.02, 0.015);
  EXPECT_EQ(seen.floor, want_floor);
  EXPECT_EQ(seen.inside, want_floor + want_top);
  EXPECT_GT(want_floor, 200);

  // The bound: too large where enough of the footprint is floor, each sigma half its extent.
  Obstacle ob;
  ob.length = 0.20, ob.width = 0.10, ob.height = 0.10, ob.extent_along_walk = 0.15;
  ob.sigma_length = 0.002, ob.sigma_width = 0.001, ob.sigma_height = 0.001;
  Obstacle fine = ob;
  nlohmann::json fig = BoundSigmasByFloorUnderBox(top, 200, 0.2, &fine);
  EXPECT_FALSE(fig.at("too_large").get<bool>());
  EXPECT_DOUBLE_EQ(*fine.sigma_length, 0.002);
  fig = BoundSigmasByFloorUnderBox(seen, 200, 0.2, &ob);
  EXPECT_TRUE(fig.at("too_large").get<bool>());
  EXPECT_DOUBLE_EQ(*ob.sigma_length, 0.10);
  EXPECT_DOUBLE_EQ(*ob.sigma_width, 0.05);
  EXPECT_DOUBLE_EQ(*ob.sigma_height, 0.001);
  Obstacle few = fine;  // floor points under the box, but a small part of what is seen there
  const FloorUnderBox mostly_top{10 * seen.floor, seen.floor};
  EXPECT_FALSE(BoundSigmasByFloorUnderBox(mostly_top, 200, 0.2, &few).at("too_large").get<bool>());
}

// The decision's upper bound: the extent along the walk plus `sigmas` times the larger
// of the length's and width's 1-sigma, the height plus `height_sigmas` times its own.
TEST(FreeSpace, DecisionMarginsPerAxis) {
  Obstacle ob;
  ob.height = 0.10, ob.extent_along_walk = 0.12;
  ob.sigma_length = 0.004, ob.sigma_width = 0.002, ob.sigma_height = 0.001;
  RobotSpec robot;
  const StageReport r = DecideOnUpperBound(robot, 3.0, 4.5, &ob);
  EXPECT_EQ(r.name, "decision");
  EXPECT_DOUBLE_EQ(r.figures.at("height_margin").get<double>(), 4.5 * 0.001);
  EXPECT_DOUBLE_EQ(r.figures.at("extent_margin").get<double>(), 3.0 * 0.004);
  EXPECT_DOUBLE_EQ(ob.decision.step_height, 0.10 + 4.5 * 0.001 + robot.clearance);
  EXPECT_DOUBLE_EQ(ob.decision.step_length, 0.12 + 3.0 * 0.004 + robot.foot_length + 2 * robot.clearance);
  // A height near the robot's limit: crossable on 3 of its sigmas, not on 4.5.
  Obstacle near = ob;
  near.height = robot.max_step_height - robot.clearance - 0.004;
  DecideOnUpperBound(robot, 3.0, 3.0, &near);
  EXPECT_TRUE(near.decision.crossable);
  DecideOnUpperBound(robot, 3.0, 4.5, &near);
  EXPECT_FALSE(near.decision.crossable);
}

// An extent both of whose faces' far floor shows no disparity gets the unseen term in
// quadrature; one face seen is enough to leave it alone; the axes follow x_is_length.
TEST(FreeSpace, UnseenExtentsWiden) {
  Obstacle fit;
  fit.length = 0.20, fit.width = 0.12, fit.height = 0.10, fit.extent_along_walk = 0.12;
  fit.sigma_length = 0.003, fit.sigma_width = 0.004, fit.sigma_height = 0.001;
  FreeSpaceRoom room;
  room.seen = {0.01, 0.02, 0.01, 0.6, 0.9};  // x's faces unseen, one of y's seen
  Obstacle ob = fit;
  nlohmann::json fig = WidenUnseenExtents(room, /*x_is_length=*/true, 0.05, 0.004, &ob);
  EXPECT_NEAR(*ob.sigma_length, 0.005, 1e-15);  // hypot(3, 4) mm
  EXPECT_DOUBLE_EQ(*ob.sigma_width, 0.004);
  EXPECT_DOUBLE_EQ(*ob.sigma_height, 0.001);
  EXPECT_EQ(fig.at("unseen"), nlohmann::json({true, false}));
  ob = fit;
  fig = WidenUnseenExtents(room, /*x_is_length=*/false, 0.05, 0.004, &ob);
  EXPECT_DOUBLE_EQ(*ob.sigma_length, 0.003);
  EXPECT_NEAR(*ob.sigma_width, std::hypot(0.004, 0.004), 1e-15);
  EXPECT_EQ(fig.at("unseen"), nlohmann::json({false, true}));
  room.seen = {0.3, 0.3, 0.3, 0.3, 0.9};  // every face's floor seen: unchanged
  ob = fit;
  WidenUnseenExtents(room, true, 0.05, 0.004, &ob);
  EXPECT_DOUBLE_EQ(*ob.sigma_length, 0.003);
  EXPECT_DOUBLE_EQ(*ob.sigma_width, 0.004);
}

}  // namespace free_space_test
}  // namespace
}  // namespace stepover::pipeline
