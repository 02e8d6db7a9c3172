#include "pipeline/paper/paper_method.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/stage_timer.h"
#include "core/stats.h"

namespace stepover::pipeline {

void PaperOptions::Check() const {
  segmentation.Check();
  sparse.Check();
  growing.Check();
  height.Check();
  triangulation.Check();
  extents.Check();
  STEPOVER_CHECK_GE(seg_max_patch_fraction, 0.0);
  STEPOVER_CHECK_MSG(std::isfinite(max_disparity), "max_disparity = " + std::to_string(max_disparity));
}

namespace {
double AutoMaxDisparity(const StereoInput& in, const PaperOptions& o) {
  if (o.max_disparity > 0) return o.max_disparity;
  const int W = in.left.cols, H = in.left.rows;
  if (in.calib.floor_plane) {
    const double d = FloorDisparity(in.calib, 0.5 * (W - 1), H - 1);
    if (d > 0) return std::min(1.5 * d + 4.0, static_cast<double>(W - 1));
  }
  return 0.25 * W;
}

double MedianDisparity(const std::vector<SparseMatch>& m) {
  std::vector<double> d;
  for (const auto& s : m) d.push_back(s.disparity);
  return UpperMedian(d);
}
}  // namespace

Measurement MeasurePaper(const StereoInput& in, const PaperOptions& o, PaperDetails* details) {
  o.Check();
  StageTimer total;
  PaperDetails local;
  PaperDetails& D = details ? *details : local;
  Measurement m;
  m.method = "paper";
  const double max_disp = AutoMaxDisparity(in, o);
  auto finish = [&](const std::string& reason) {
    m.reason = reason;
    m.total_ms = total.ms();
    return m;
  };

  // 1. HSI segmentation (eqs. 1-4), both images.
  StageTimer t_seg;
  bool patch_moved = false;
  D.seg_left = SegmentObstacleFreePatch(in.left, o.segmentation, &in.calib, o.seg_max_patch_fraction, nullptr,
                                        &patch_moved);
  cv::Mat mask_right;
  if (D.seg_left.found) {
    if (o.right_mask == PaperOptions::RightMask::kSegmentRight) {
      D.seg_right = SegmentRightFromLeft(in.right, D.seg_left, o.segmentation, max_disp);
      mask_right = D.seg_right.mask;
    } else {
      mask_right = SweepMaskLeft(D.seg_left.mask, 0, static_cast<int>(std::ceil(max_disp)));
    }
  }
  m.mask = D.seg_left.mask;
  {
    StageReport r{"segmentation", t_seg.ms(), D.seg_left.Figures()};
    if (patch_moved) r.figures["patch_moved"] = true;
    r.figures["mask_area_right"] = mask_right.empty() ? 0 : cv::countNonZero(mask_right);
    r.figures["right_mask"] = o.right_mask == PaperOptions::RightMask::kSegmentRight ? "segment_right" : "sweep_left";
    r.figures["max_disparity"] = max_disp;
    m.stages.push_back(r);
  }
  if (!D.seg_left.found) return finish(D.seg_left.reason);
  if (cv::countNonZero(mask_right) == 0) return finish("segmentation: the obstacle is not found in the right image");

  // 2. Sparse matching: SIFT in the masks, ratio + mutual, row constraint, RANSAC.
  SparseMatchingOptions so = o.sparse;
  so.max_disparity = std::min(so.max_disparity, max_disp);
  // The correlations (SIFT's refinement, grid seeds, region growing) read the left image
  // in the mask, the right one up to max_disp to its left, each within its window and a
  // few pixels of search (sub-pixel steps, the refinement's search): `reach` around those.
  const cv::Rect mb = cv::boundingRect(D.seg_left.mask);
  const int reach = std::max({o.sparse.refine_radius + 2, o.grid_seeds.window_radius, o.growing.window_radius}) +
                    o.sparse.refine_search + 4;
  const int dmax = static_cast<int>(std::ceil(max_disp));
  MatchingAreas areas;
  areas.left = cv::Rect(mb.x - reach, mb.y - reach, mb.width + 2 * reach, mb.height + 2 * reach);
  areas.right = cv::Rect(mb.x - dmax - reach, mb.y - reach, mb.width + dmax + 2 * reach, mb.height + 2 * reach);
  // SIFT's crops (MatchSparse: each mask's bounding box widened by crop_margin).
  if (o.sparse.crop_to_mask) {
    const int c = o.sparse.crop_margin;
    const cv::Rect rb = cv::boundingRect(mask_right);
    areas.left_8u = cv::Rect(mb.x - c, mb.y - c, mb.width + 2 * c, mb.height + 2 * c);
    areas.right_8u = cv::Rect(rb.x - c, rb.y - c, rb.width + 2 * c, rb.height + 2 * c);
  }
  const MatchingImages mi = MakeMatchingImages(in.left, in.right, D.seg_left.mask, o.matching_image, areas);
  D.sparse = MatchSparse(mi.left_8u, mi.right_8u, D.seg_left.mask, mask_right, so, mi.left, mi.right);
  {
    StageReport r{"sparse_matching", D.sparse.ms, D.sparse.Figures()};
    r.figures["median_disparity"] = MedianDisparity(D.sparse.inliers);
    r.figures["grey_axis_bgr"] = {mi.axis[0], mi.axis[1], mi.axis[2]};
    m.stages.push_back(r);
  }
  // 3. Dense matching by region growing from the sparse matches (and, when SIFT gives
  // too few, from grid block matching bounded below by the floor's disparity).
  StageTimer t_grow;
  std::vector<DenseSeed> seeds;
  for (const auto& s : D.sparse.inliers) seeds.push_back(DenseSeed{s.left, s.disparity});
  int grid_seeds = 0;
  if (static_cast<int>(seeds.size()) < o.min_sift_seeds) {
    auto floor_d = [&](int x, int y) {
      return in.calib.floor_plane ? std::max(0.0, FloorDisparity(in.calib, x, y)) : 0.0;
    };
    const std::vector<DenseSeed> g = GridSeeds(mi.left, mi.right, D.seg_left.mask, floor_d, max_disp, o.grid_seeds);
    grid_seeds = static_cast<int>(g.size());
    seeds.insert(seeds.end(), g.begin(), g.end());
  }
  if (seeds.empty()) return finish("sparse_matching: no SIFT match survived in the obstacle region, and no grid seed");
  RegionGrowingOptions go = o.growing;
  go.max_disparity = std::min(go.max_disparity, max_disp);
  D.dense = GrowRegions(mi.left, mi.right, D.seg_left.mask, seeds, go);
  m.disparity = D.dense.disparity;
  {
    StageReport r{"region_growing", t_grow.ms(), D.dense.Figures()};
    r.figures["sift_seeds"] = D.sparse.inliers.size();
    r.figures["grid_seeds"] = grid_seeds;
    m.stages.push_back(r);
  }
  if (D.dense.matched == 0) return finish("region_growing: no dense match grew from the seeds");

  // 4. Height (eqs. 5-8) on the top edge.
  D.height = EstimateHeight(D.seg_left.mask, D.dense.disparity, in.calib, o.height);
  m.stages.push_back({"height", D.height.ms, D.height.Figures()});
  if (!D.height.ok) return finish(D.height.reason);

  // 5. Triangulation (eqs. 9-12) of every dense match.
  // Region growing matches in the left mask only.
  D.cloud = TriangulateDisparity(D.dense.disparity, in.calib.P1, in.calib.P2, o.triangulation, mb);
  m.stages.push_back({"triangulation", D.cloud.ms, D.cloud.Figures()});

  // 6. Extents, ratio, scale by PH.
  D.extents = MeasureExtents(D.cloud.points, D.height.height, in.calib, o.extents);
  m.stages.push_back({"extents", D.extents.ms, D.extents.Figures()});
  if (!D.extents.ok) return finish(D.extents.reason);

  // 7. Decision.
  StageTimer t_dec;
  Obstacle ob;
  ob.length = D.extents.length;
  ob.width = D.extents.width;
  ob.height = D.extents.height;
  ob.footprint_floor = D.extents.footprint;
  ob.distance = D.extents.distance;
  ob.extent_along_walk = D.extents.extent_along_walk;
  ob.decision = Decide(o.robot, ob.height, ob.extent_along_walk);
  m.stages.push_back({"decision", t_dec.ms(),
                      {{"crossable", ob.decision.crossable},
                       {"step_height", ob.decision.step_height},
                       {"step_length", ob.decision.step_length},
                       {"robot",
                        {{"max_step_height", o.robot.max_step_height},
                         {"max_step_length", o.robot.max_step_length},
                         {"foot_length", o.robot.foot_length},
                         {"clearance", o.robot.clearance}}}}});
  m.obstacles.push_back(ob);
  return finish("");
}

}  // namespace stepover::pipeline
