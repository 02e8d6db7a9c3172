#pragma once
// The Embree 3 scene of a stepover Scene: one triangle geometry per object, so the
// hit's geomID names the instance (0 = floor, k = boxes[k-1]). Keeps a double
// precision copy of every triangle so that ground truth can recompute the hit
// distance exactly against the hit triangle's plane.
#include <cstdint>
#include <vector>

#include <embree3/rtcore.h>
#include <Eigen/Core>

#include "render/scene.h"

namespace stepover::render {

// A triangle in double precision with its outward unit normal and the 2-D
// coordinate frame of the surface it belongs to (for texturing).
struct SurfaceTriangle {
  Eigen::Vector3d v0, v1, v2;
  Eigen::Vector3d normal;     // outward, unit
  double plane_d = 0;         // normal . X + plane_d = 0 on the triangle's plane
  Eigen::Vector3d uv_origin;  // surface coordinates: u = (X - o) . u_axis, v = (X - o) . v_axis
  Eigen::Vector3d u_axis, v_axis;
};

// One object of the scene: its triangles (primID indexes them) and material.
struct SurfaceObject {
  std::vector<SurfaceTriangle> triangles;
  const Material* material = nullptr;
  uint64_t texture_seed = 0;
};

class EmbreeScene {
 public:
  // Builds the device and scene. `scene` must outlive this object (materials are referenced).
  explicit EmbreeScene(const Scene& scene);
  ~EmbreeScene();
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  RTCScene handle() const { return scene_; }
  const std::vector<SurfaceObject>& objects() const { return objects_; }
  const SurfaceTriangle& Triangle(unsigned geom_id, unsigned prim_id) const {
    return objects_[geom_id].triangles[prim_id];
  }

  // Streams of rays (stride sizeof(RTCRayHit) / sizeof(RTCRay)). `coherent` marks
  // primary rays of one tile (RTC_INTERSECT_CONTEXT_FLAG_COHERENT).
  void Intersect(std::vector<RTCRayHit>& rays, bool coherent) const;
  void Occluded(std::vector<RTCRay>& rays, bool coherent) const;

  // The exact (double) ray parameter of the hit against triangle (geom, prim)'s
  // plane, for origin o and direction d (not necessarily unit).
  double ExactHitDistance(unsigned geom_id, unsigned prim_id, const Eigen::Vector3d& o, const Eigen::Vector3d& d) const;

 private:
  void AddObject(SurfaceObject obj);
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
  std::vector<SurfaceObject> objects_;
};

}  // namespace stepover::render
