#pragma once
// Ray casting of one eye of the rig (issue 2, item 3): stratified jittered
// antialiasing, Lambertian shading under a sun with soft shadows and a constant
// ambient, and the exact per-pixel-centre ground truth (depth, instance mask, 3-D
// point). Parallel over image tiles (TBB); rays go to Embree as streams per tile.
//
// Radiometric convention (linear units): for a surface point with albedo a (the
// material colour times its texture), normal n and sun direction l,
//   L = a / pi * E_sun * c_sun * <max(0, n.l_i) V_i>_i  +  a * L_amb * c_amb,
// where E_sun is `lights.sun.irradiance` (on a surface facing the sun), c_sun and
// c_amb the light colours, V_i the visibility of the i-th of `render.shadow_rays`
// directions sampled uniformly in the sun's disc, and L_amb the ambient radiance
// (a uniform sky of radiance L_amb gives a Lambertian surface the radiance a * L_amb).
// A ray that hits nothing sees that sky: L = L_amb * c_amb.
#include <cstdint>

#include <opencv2/core.hpp>

#include "core/geometry.h"
#include "render/embree_scene.h"
#include "render/scene.h"

namespace stepover {
class Progress;
}

namespace stepover::render {

struct EyeImages {
  cv::Mat radiance;  // CV_32FC3, BGR, linear, averaged over the pixel's samples
  cv::Mat depth;     // CV_32FC1, Z (m) along the optical axis of the pixel-centre ray, inf = no hit
  cv::Mat mask;      // CV_16UC1, 0 floor, k boxes[k-1], 65535 nothing
  cv::Mat points;    // CV_64FC3, world point of the pixel-centre ray (NaN = no hit), exact (double)
  long primary_rays = 0, shadow_rays = 0;
};

class Renderer {
 public:
  Renderer(const Scene& scene, const EmbreeScene& embree) : scene_(scene), embree_(embree) {}

  // Renders the view of a camera with pose `pose` and the scene's intrinsics.
  // `eye` (0 left, 1 right) keys the random streams. `progress` (may be null) gets
  // one unit per tile.
  EyeImages RenderEye(const Pose& pose, int eye, Progress* progress) const;

  // occlusion_left: 255 where the left pixel's 3-D point is hidden from the camera
  // at `other` (a segment from that optical centre to the point is blocked) or
  // projects outside its image / behind it; 0 where visible or where the left ray
  // hit nothing.
  cv::Mat OcclusionMask(const cv::Mat& points, const Pose& other) const;

  // The number of tiles of one eye (progress totals).
  int TileCount() const;

 private:
  // Returns the number of shadow rays cast.
  long RenderTile(const Pose& pose, int eye, int x0, int y0, int x1, int y1, EyeImages& out) const;
  const Scene& scene_;
  const EmbreeScene& embree_;
};

// Camera-frame direction of the ray through pixel (u, v): ((u - cx)/fx, (v - cy)/fy, 1).
inline Eigen::Vector3d PixelDirection(const CameraSpec& cam, double u, double v) {
  return Eigen::Vector3d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
}

}  // namespace stepover::render
