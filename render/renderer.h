#pragma once
// Ray casting of one eye of the rig (issues 2 and 10): stratified jittered
// antialiasing, Lambertian shading under a sun with soft shadows and a constant
// ambient, and the exact per-pixel-centre ground truth (depth, instance mask,
// occlusion). Parallel over image tiles (TBB). Per tile, the rays go to Embree as SOA
// streams (rtcIntersectNp / rtcOccludedNp, coherent), and ray set-up and shading are
// float loops over the tile's samples that the compiler vectorises (render/simd.h);
// only the ground truth is computed in double.
//
// Radiometric convention (linear units): for a surface point with albedo a (the
// material colour times its texture), normal n and sun direction l,
//   L = a / pi * E_sun * c_sun * <max(0, n.l_i) V_i>_i  +  a * L_amb * c_amb,
// where E_sun is `lights.sun.irradiance` (on a surface facing the sun), c_sun and
// c_amb the light colours, V_i the visibility of a direction l_i in the sun's disc, the
// mean <.> over the disc, and L_amb the ambient radiance (a uniform sky of radiance
// L_amb gives a Lambertian surface the radiance a * L_amb). A ray that hits nothing
// sees that sky: L = L_amb * c_amb. A pixel's value is the mean of its samples' L.
//
// Sampling: a pixel's `render.spp` samples (rounded up to a square, grid x grid) are
// jittered in the strata of a grid x grid division of the pixel. A sample's k sun rays
// go to the k equal-area rings of a Vogel spiral over the sun's disc, each jittered within
// its ring, the spiral turned at random per sample (uniform over the disc, so unbiased).
// Shadow rays go where the noise is: each sample first casts one; a tile in
// which that finds a shadow's edge (both lit and blocked samples) is shaded again with
// `render.shadow_rays` rays per sample (its first pass discarded), the penumbra's
// sampling as before issue 10; full light, umbra and a point-like sun (angular_diameter
// 0) keep one ray per sample, where more would only confirm it. (A tile that a penumbra
// only grazes, so that none of its first rays differs, keeps them: a bias towards 0 or 1
// of at most those few pixels' partial values.)
#include <cstdint>
#include <memory>

#include <opencv2/core.hpp>

#include "core/geometry.h"
#include "render/embree_scene.h"
#include "render/scene.h"

namespace stepover {
class Progress;
}

namespace stepover::render {

struct EyeImages {
  cv::Mat radiance;   // CV_32FC3, BGR, linear, averaged over the pixel's samples
  cv::Mat depth;      // CV_32FC1, Z (m) along the optical axis of the pixel-centre ray, inf = no hit
  cv::Mat mask;       // CV_16UC1, 0 floor, k boxes[k-1], 65535 nothing
  cv::Mat occlusion;  // CV_8UC1 (when asked for, see RenderEye), 255 = hidden from the other camera
  long primary_rays = 0, shadow_rays = 0, occlusion_rays = 0;
};

class Renderer {
 public:
  Renderer(const Scene& scene, const EmbreeScene& embree);

  // Renders the view of a camera with pose `pose` and the scene's intrinsics. `eye`
  // (0 left, 1 right) keys the random numbers. With `hidden_from` (may be null), also
  // `occlusion`: 255 where the pixel-centre ray's 3-D point is hidden from a camera at
  // that pose (the segment from its optical centre to the point is blocked) or projects
  // outside its image or behind it; 0 where visible or where the ray hit nothing.
  // `progress` (may be null) gets one unit per tile.
  EyeImages RenderEye(const Pose& pose, int eye, const Pose* hidden_from, Progress* progress) const;

  // The number of tiles of one eye (progress totals).
  int TileCount() const;

  // Samples per pixel as rendered (spp rounded up to a square: grid x grid), and shadow
  // rays per sample in a penumbra (see the sampling note above).
  int Grid() const { return grid_; }
  int PenumbraRaysPerSample() const { return penumbra_rays_; }

 private:
  struct Eye;  // one eye's constants (renderer.cc)
  // Renders pixels [x0, x0 + w) x [y0, y0 + h); returns the shadow and occlusion rays cast.
  void RenderTile(const Eye& e, int x0, int y0, int w, int h, EyeImages& out, long* shadow, long* occlusion) const;

  const Scene& scene_;
  const EmbreeScene& embree_;
  int grid_ = 1, penumbra_rays_ = 1;
  struct Triangles;  // per-triangle tables for the shading loops (renderer.cc)
  std::shared_ptr<const Triangles> tri_;
};

// Camera-frame direction of the ray through pixel (u, v): ((u - cx)/fx, (v - cy)/fy, 1).
inline Eigen::Vector3d PixelDirection(const CameraSpec& cam, double u, double v) {
  return Eigen::Vector3d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
}

}  // namespace stepover::render
