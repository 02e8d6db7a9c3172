// The obstacle cluster on a synthetic cloud, no rendering: a floor, the box in the
// walking path, a farther one in the path, one beside it and a speck of noise, seen
// from a pitched rig. The nearest box in the path is chosen, with exactly its points.
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "core/geometry.h"
#include "pipeline/robust/obstacle_cluster.h"

namespace stepover::pipeline {
namespace {
namespace obstacle_cluster_test {

struct World {
  Pose cam;
  FloorFrame frame;  // = the world frame here (yaw 0: X ahead, origin below the camera)
  Cloud cloud;
  int box_points = 0;  // the near box's points at least min_height (8 mm) high
  int low_points = 0;  // every point below it (floor, boxes' lowest rows)
};

void Add(World* w, const Eigen::Vector3d& p) {
  w->cloud.xyz.push_back(w->cam.ToCamera(p));
  w->cloud.bgr.emplace_back(128, 128, 128);
}

// Top and front face (x = x0) of an axis-aligned box, 4 mm grid. Returns the points
// at least 8 mm high.
int AddBox(World* w, double x0, double y0, double len, double wid, double h, double gap_y = 0) {
  int high = 0;
  const int ni = static_cast<int>(std::round(len / 0.004)), nj = static_cast<int>(std::round(wid / 0.004));
  for (int j = 0; j <= nj; ++j) {
    const double y = y0 - wid / 2 + wid * j / nj;
    if (gap_y > 0 && std::abs(y - y0) < gap_y / 2) continue;  // a strip where matching failed
    for (int i = 0; i <= ni; ++i) Add(w, {x0 + len * i / ni, y, h}), ++high;
    for (int k = 0; 0.004 * k < h - 1e-9; ++k) {
      Add(w, {x0, y, 0.004 * k});
      if (k >= 2) ++high;
      else ++w->low_points;  // z = 0, 4 mm
    }
  }
  return high;
}

void AddFloor(World* w) {
  for (int i = 0; i <= 100; ++i)
    for (int j = 0; j <= 80; ++j) Add(w, {0.2 + 0.01 * i, -0.4 + 0.01 * j, 0.0}), ++w->low_points;
}

World MakeWorld(double gap_y = 0) {
  World w;
  w.cam.R = CameraRotation(0, 30, 0);
  w.cam.t = Eigen::Vector3d(0, 0, 0.40);
  w.frame = MakeFloorFrame(FloorInCamera(w.cam));
  AddFloor(&w);
  w.box_points = AddBox(&w, 0.40, 0.0, 0.05, 0.10, 0.12, gap_y);
  AddBox(&w, 0.90, 0.05, 0.05, 0.10, 0.10);  // farther, in the path
  AddBox(&w, 0.60, 0.50, 0.05, 0.10, 0.10);  // beside the path (|Y| > 0.30)
  for (int k = 0; k < 10; ++k) Add(&w, {0.5 + 0.002 * k, -0.2, 0.05});  // a speck: 10 < 60 points
  return w;
}

TEST(ClusterObstacle, NearestBoxInThePath) {
  const World w = MakeWorld();
  ObstacleClusterOptions o;
  o.merge_distance = 0;
  const ObstacleClusterResult r = ClusterObstacle(w.cloud, w.frame, o);
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_EQ(r.clusters, 3);  // the three boxes; the speck is too small
  EXPECT_EQ(r.in_path, 2);
  EXPECT_EQ(static_cast<int>(r.points.size()), w.box_points);
  EXPECT_EQ(r.points.size(), r.cloud_indices.size());
  EXPECT_NEAR(r.nearest_x, 0.40, 1e-9);
  for (const auto& p : r.points) {
    EXPECT_NEAR(p.x(), 0.425, 0.025 + 1e-9);
    EXPECT_LE(std::abs(p.y()), 0.05 + 1e-9);
    EXPECT_GE(p.z(), o.min_height);
  }
  // Below min_height: the floor and the box's lowest rows (free-space evidence).
  EXPECT_EQ(static_cast<int>(r.floor_points.size()), w.low_points);
  EXPECT_EQ(r.merged, 0);
}

TEST(ClusterObstacle, SplitBoxIsMergedBack) {
  const World w = MakeWorld(0.010);  // a strip without points (12 mm between rows) splits the box
  ObstacleClusterOptions o;
  o.merge_distance = 0;
  const ObstacleClusterResult split = ClusterObstacle(w.cloud, w.frame, o);
  ASSERT_TRUE(split.found);
  EXPECT_EQ(split.clusters, 4);
  EXPECT_LT(static_cast<int>(split.points.size()), w.box_points);
  const ObstacleClusterResult merged = ClusterObstacle(w.cloud, w.frame, ObstacleClusterOptions{});  // 15 mm
  ASSERT_TRUE(merged.found);
  EXPECT_EQ(merged.merged, 1);
  EXPECT_EQ(static_cast<int>(merged.points.size()), w.box_points);
}

TEST(ClusterObstacle, MergeStopsAtTheExtent) {
  const World w = MakeWorld(0.010);
  ObstacleClusterOptions o;
  o.merge_distance = 0.05;
  o.max_merged_extent = 0.001;  // no merged footprint is this small
  const ObstacleClusterResult r = ClusterObstacle(w.cloud, w.frame, o);
  ASSERT_TRUE(r.found);
  EXPECT_EQ(r.merged, 0);
  EXPECT_LT(static_cast<int>(r.points.size()), w.box_points);
}

// A piece too small to be chosen (a box's short edge) merges into the chosen cluster
// when min_merge_points allows it.
TEST(ClusterObstacle, SmallPiecesMergeIntoTheChosenOne) {
  World w = MakeWorld();
  const int piece = AddBox(&w, 0.40, 0.09, 0.012, 0.012, 0.04);  // 4 cm beside the near box
  ASSERT_LT(piece, 60);
  ASSERT_GT(piece, 10);
  ObstacleClusterOptions o;
  o.merge_distance = 0.05;
  const ObstacleClusterResult alone = ClusterObstacle(w.cloud, w.frame, o);
  ASSERT_TRUE(alone.found);
  EXPECT_EQ(alone.merged, 0);
  EXPECT_EQ(static_cast<int>(alone.points.size()), w.box_points);
  o.min_merge_points = 10;
  const ObstacleClusterResult merged = ClusterObstacle(w.cloud, w.frame, o);
  ASSERT_TRUE(merged.found);
  EXPECT_EQ(merged.merged, 1);
  EXPECT_EQ(static_cast<int>(merged.points.size()), w.box_points + piece);
  EXPECT_EQ(merged.clusters, alone.clusters);  // pieces are not counted as clusters
}

// Outlier removal over the points above the floor (outlier_mean_k): a spike of stray
// points off the near box's top, 7 mm apart (within the cluster tolerance, so it joins
// the box and stretches its footprint), is cut back; the box's own points all stay.
TEST(ClusterObstacle, StrayPointsAboveTheFloorRemoved) {
  World w = MakeWorld();
  for (int k = 1; k <= 6; ++k) Add(&w, {0.45 + 0.007 * k, 0.0, 0.12});
  ObstacleClusterOptions o;
  o.merge_distance = 0;
  const ObstacleClusterResult with_spike = ClusterObstacle(w.cloud, w.frame, o);
  ASSERT_TRUE(with_spike.found);
  EXPECT_EQ(static_cast<int>(with_spike.points.size()), w.box_points + 6);
  o.outlier_mean_k = 16;
  const ObstacleClusterResult r = ClusterObstacle(w.cloud, w.frame, o);
  ASSERT_TRUE(r.found) << r.reason;
  // The box's own points all stay; of the spike, only the two nearest the box (their
  // neighbours are the box's): its end no longer stretches the footprint.
  int box = 0;
  for (const auto& p : r.points) {
    box += p.x() <= 0.45 + 1e-9;
    EXPECT_LE(p.x(), 0.45 + 0.014 + 1e-9);
  }
  EXPECT_EQ(box, w.box_points);
  EXPECT_EQ(static_cast<int>(r.points.size()), w.box_points + 2);
}

TEST(ClusterObstacle, NothingInThePath) {
  World w;
  w.cam.R = CameraRotation(0, 30, 0);
  w.cam.t = Eigen::Vector3d(0, 0, 0.40);
  w.frame = MakeFloorFrame(FloorInCamera(w.cam));
  AddFloor(&w);
  const ObstacleClusterResult none = ClusterObstacle(w.cloud, w.frame, ObstacleClusterOptions{});
  EXPECT_FALSE(none.found);
  EXPECT_NE(none.reason.find("too few points above the floor"), std::string::npos) << none.reason;
  AddBox(&w, 0.60, 0.50, 0.05, 0.10, 0.10);
  const ObstacleClusterResult beside = ClusterObstacle(w.cloud, w.frame, ObstacleClusterOptions{});
  EXPECT_FALSE(beside.found);
  EXPECT_NE(beside.reason.find("no cluster in the walking path"), std::string::npos) << beside.reason;
}

}  // namespace obstacle_cluster_test
}  // namespace
}  // namespace stepover::pipeline
