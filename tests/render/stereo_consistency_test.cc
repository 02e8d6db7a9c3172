// Stereo consistency (issue 2): for non-occluded left pixels disp0(x, y) equals
// disp1(x - disp0, y) within 0.05 px, and the occlusion marks agree with what the
// right camera's rays see (depth_right / disp1 at the point's projection).
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "render/embree_scene.h"
#include "render/renderer.h"
#include "render/stereo_pair.h"
#include "test_scenes.h"

namespace stepover::render {
namespace {
namespace stereo_consistency_test {

void InitRayHit(RTCRayHit& rh, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  rh.ray.org_x = float(o.x()), rh.ray.org_y = float(o.y()), rh.ray.org_z = float(o.z());
  rh.ray.dir_x = float(d.x()), rh.ray.dir_y = float(d.y()), rh.ray.dir_z = float(d.z());
  rh.ray.tnear = 0, rh.ray.tfar = INFINITY, rh.ray.time = 0, rh.ray.mask = ~0u, rh.ray.id = 0, rh.ray.flags = 0;
  rh.hit.geomID = rh.hit.primID = rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

// disp1 at sub-pixel column xr of row y by linear interpolation, when the two
// neighbouring pixels lie on one smooth surface (same instance, affine disparity:
// small second differences), else NaN. Disparity is affine in (x, y) on a plane,
// so interpolation is exact there.
double SmoothDisp1(const StereoPair& p, int y, double xr) {
  const int x0 = static_cast<int>(std::floor(xr));
  if (x0 < 1 || x0 + 2 >= p.disp1.cols) return NAN;
  if (y < 1 || y + 1 >= p.disp1.rows) return NAN;
  const uint16_t id = p.mask_right.at<uint16_t>(y, x0);
  if (id == 65535) return NAN;
  // The same instance on the 4 x 3 block around the projection (no silhouette tip
  // can pass between the two pixel centres used).
  for (int j = -1; j <= 1; ++j)
    for (int k = -1; k <= 2; ++k)
      if (p.mask_right.at<uint16_t>(y + j, x0 + k) != id) return NAN;
  const float* d = p.disp1.ptr<float>(y);
  const double dd0 = d[x0 - 1] - 2.0 * d[x0] + d[x0 + 1], dd1 = d[x0] - 2.0 * d[x0 + 1] + d[x0 + 2];
  if (std::abs(dd0) > 1e-3 || std::abs(dd1) > 1e-3) return NAN;
  const double a = xr - x0;
  return (1 - a) * d[x0] + a * d[x0 + 1];
}

void Check(const Scene& scene) {
  RenderOptions opt;
  opt.progress = false;
  const StereoPair p = RenderStereoPair(scene, opt);
  long consistent = 0, occluded_checked = 0, outside = 0, skipped = 0;
  long ray_checked = 0, ray_hidden = 0, ray_disagree = 0;
  const EmbreeScene embree(scene);
  const Pose right = scene.camera.RightPose();
  double worst = 0;
  for (int y = 0; y < p.disp0.rows; ++y) {
    for (int x = 0; x < p.disp0.cols; ++x) {
      const float d0 = p.disp0.at<float>(y, x);
      const bool occ = p.occlusion_left.at<uint8_t>(y, x) == 255;
      if (!std::isfinite(d0)) {
        EXPECT_FALSE(occ) << "a pixel that sees nothing is not marked occluded";
        continue;
      }
      const double xr = x - d0;
      if (xr < -0.5 || xr > p.disp1.cols - 0.5) {
        // The point projects outside the right image: hidden from the right camera.
        EXPECT_TRUE(occ) << x << "," << y;
        ++outside;
        continue;
      }
      // The right camera's own ray through the projection, cast independently.
      const Eigen::Vector3d d = right.R * PixelDirection(scene.camera, xr, y);
      std::vector<RTCRayHit> ray(1);
      InitRayHit(ray[0], right.t, d);
      embree.Intersect(ray, false);
      const double z_left = p.depth_left.at<float>(y, x);
      const double z_right = ray[0].hit.geomID == RTC_INVALID_GEOMETRY_ID
                                 ? INFINITY
                                 : embree.ExactHitDistance(ray[0].hit.geomID, ray[0].hit.primID, right.t, d);
      // Hidden: the right ray stops clearly before the point (1e-4 relative: beyond
      // float round-off of the stored depth, far below any real occluder's gap).
      const bool hidden = z_right < z_left * (1 - 1e-4);
      if (hidden != occ) {
        ++ray_disagree;
        if (ray_disagree < 5) ADD_FAILURE() << "occlusion " << occ << " but right ray depth " << z_right << " vs " << z_left << " at " << x << "," << y;
      }
      ray_hidden += hidden;
      ++ray_checked;
      bool left_uniform = x > 0 && y > 0 && x + 1 < p.disp0.cols && y + 1 < p.disp0.rows;
      for (int j = -1; j <= 1 && left_uniform; ++j)
        for (int k = -1; k <= 1 && left_uniform; ++k)
          left_uniform = p.mask_left.at<uint16_t>(y + j, x + k) == p.mask_left.at<uint16_t>(y, x);
      const double d1 = left_uniform ? SmoothDisp1(p, y, xr) : NAN;
      if (std::isnan(d1)) {
        ++skipped;  // at a depth edge or crease of the right view
        continue;
      }
      if (occ) {
        // The right camera's ray through the projection sees something nearer.
        EXPECT_GT(d1, d0 + 0.05) << "occluded pixel " << x << "," << y << " d0 " << d0 << " d1 " << d1;
        ++occluded_checked;
      } else {
        EXPECT_NEAR(d1, d0, 0.05) << "visible pixel " << x << "," << y;
        worst = std::max(worst, std::abs(d1 - d0));
        ++consistent;
      }
    }
  }
  const long n = static_cast<long>(p.disp0.total());
  std::printf("%s: %ld consistent (worst %.2e px), %ld occluded checked, %ld outside, %ld skipped of %ld; "
              "right rays: %ld cast, %ld hidden, %ld disagree\n",
              scene.name.c_str(), consistent, worst, occluded_checked, outside, skipped, n, ray_checked, ray_hidden,
              ray_disagree);
  EXPECT_EQ(ray_disagree, 0);
  EXPECT_GT(ray_hidden, 0);
  EXPECT_GT(consistent, n * 3 / 4);
  EXPECT_GT(outside, 0);
}

TEST(StereoConsistency, PaperBox) {
  const Scene s = testing::SmallScene("paper_box", 1.0, 1);
  Check(s);
}

TEST(StereoConsistency, OcclusionBesideBoxes) {
  // A wide baseline makes the strip of floor hidden behind each box a few pixels wide.
  Scene s = testing::SmallScene("two_boxes", 0.5, 1);
  s.camera.baseline = 0.15;
  Check(s);
}

TEST(StereoConsistency, SmallBoxNear) { Check(testing::SmallScene("small_box_near", 0.5, 1)); }

}  // namespace stereo_consistency_test
}  // namespace
}  // namespace stepover::render
