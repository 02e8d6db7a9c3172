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

// A triangle in double precision with its outward unit normal.
struct SurfaceTriangle {
  Eigen::Vector3d v0, v1, v2;
  Eigen::Vector3d normal;  // outward, unit
  double plane_d = 0;      // normal . X + plane_d = 0 on the triangle's plane
};

// One object of the scene: its triangles (primID indexes them), material and texture
// frame. A point X of a face has the surface coordinates (u, v) = its coordinates
// (X - origin) . axis along the two frame axes that lie in the face's plane, in axis
// order (the axis along the face's normal dropped): the floor's are world X and Y, a box
// face's its two in-plane box axes.
struct SurfaceObject {
  std::vector<SurfaceTriangle> triangles;
  const Material* material = nullptr;
  uint64_t texture_seed = 0;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  // columns: the frame's unit axes
};

// A stream of rays in Embree's SOA layout (rtcIntersectNp / rtcOccludedNp): one array
// per component, reused from tile to tile. Resize keeps tnear = 0, time = 0, mask = all
// and flags = 0 for every ray; the caller sets the origin, direction and tfar (a ray with
// tfar < 0 is inactive: Embree skips it). After Intersect, tfar is the hit distance,
// geom_id / prim_id name the triangle (RTC_INVALID_GEOMETRY_ID and prim_id 0: no hit) and
// ng its geometric normal (not unit, either side); after Occluded, tfar is -inf for a
// blocked ray.
struct RayStream {
  std::vector<float> org_x, org_y, org_z, dir_x, dir_y, dir_z, tfar;
  std::vector<unsigned> geom_id, prim_id;
  std::vector<float> ng_x, ng_y, ng_z;
  size_t size() const { return size_; }
  void Resize(size_t n);
  // The ray's origin, direction and extent.
  void Set(size_t i, float ox, float oy, float oz, float dx, float dy, float dz, float t_far) {
    org_x[i] = ox, org_y[i] = oy, org_z[i] = oz, dir_x[i] = dx, dir_y[i] = dy, dir_z[i] = dz, tfar[i] = t_far;
  }

 private:
  friend class EmbreeScene;
  size_t size_ = 0;
  std::vector<float> tnear_, time_, u_, v_;
  std::vector<unsigned> mask_, id_, flags_, inst_id_;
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
  // The same for SOA streams (the renderer's): Intersect resets geom_id first.
  void Intersect(RayStream& rays, bool coherent) const;
  void Occluded(RayStream& rays, bool coherent) const;

  // Benchmarks: with a log, every SOA stream cast from now on is also appended to it (a
  // copy of the rays as cast, under a lock), so that Embree alone can replay the very
  // rays a render cast (bench/render_bench.cc). Null stops recording.
  struct RecordedStream {
    bool intersect;  // rtcIntersectNp (else rtcOccludedNp)
    RayStream rays;
  };
  void Record(std::vector<RecordedStream>* log) { log_ = log; }

  // Triangle (geom, prim)'s index among all triangles, objects in order (for flat tables).
  unsigned TriangleIndex(unsigned geom_id, unsigned prim_id) const { return first_triangle_[geom_id] + prim_id; }
  unsigned TriangleCount() const { return first_triangle_.empty() ? 0u : first_triangle_.back(); }

  // The exact (double) ray parameter of the hit against triangle (geom, prim)'s
  // plane, for origin o and direction d (not necessarily unit).
  double ExactHitDistance(unsigned geom_id, unsigned prim_id, const Eigen::Vector3d& o, const Eigen::Vector3d& d) const;

 private:
  void AddObject(SurfaceObject obj);
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
  std::vector<SurfaceObject> objects_;
  std::vector<unsigned> first_triangle_;  // per object, then the total
  std::vector<RecordedStream>* log_ = nullptr;
  void Log(bool intersect, const RayStream& rays) const;
};

}  // namespace stepover::render
