#include "render/embree_scene.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>

#include "render/random.h"

namespace stepover::render {
namespace {

void OnEmbreeError(void* /*user*/, RTCError code, const char* message) {
  // Embree reports API misuse and out-of-memory here; a renderer cannot go on.
  std::fprintf(stderr, "stepover: Embree error %d: %s\n", static_cast<int>(code), message ? message : "");
}

void ThrowOnError(RTCDevice device, const char* what) {
  const RTCError e = rtcGetDeviceError(device);
  if (e != RTC_ERROR_NONE) throw std::runtime_error(std::string("Embree failed in ") + what + " (code " + std::to_string(e) + ")");
}

SurfaceTriangle MakeTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                             const Eigen::Vector3d& normal, const Eigen::Vector3d& uv_origin,
                             const Eigen::Vector3d& u_axis, const Eigen::Vector3d& v_axis) {
  SurfaceTriangle t;
  t.v0 = a, t.v1 = b, t.v2 = c;
  t.normal = normal.normalized();
  // The plane through the three vertices, averaged for robustness.
  t.plane_d = -t.normal.dot((a + b + c) / 3.0);
  t.uv_origin = uv_origin, t.u_axis = u_axis, t.v_axis = v_axis;
  return t;
}

}  // namespace

EmbreeScene::EmbreeScene(const Scene& scene) {
  device_ = rtcNewDevice(nullptr);
  if (!device_) throw std::runtime_error("cannot create the Embree device (code " + std::to_string(rtcGetDeviceError(nullptr)) + ")");
  rtcSetDeviceErrorFunction(device_, OnEmbreeError, nullptr);
  scene_ = rtcNewScene(device_);
  // Robust traversal: no cracks at the shared edges of a box's faces.
  rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_HIGH);

  // geomID 0: the floor, a quad of size_x x size_y on Z = 0, textured in world (X, Y).
  {
    const double hx = scene.floor.size_x / 2, hy = scene.floor.size_y / 2;
    const Eigen::Vector3d c(scene.floor.center.x(), scene.floor.center.y(), 0.0);
    const Eigen::Vector3d p0 = c + Eigen::Vector3d(-hx, -hy, 0), p1 = c + Eigen::Vector3d(hx, -hy, 0),
                          p2 = c + Eigen::Vector3d(hx, hy, 0), p3 = c + Eigen::Vector3d(-hx, hy, 0);
    const Eigen::Vector3d n = Eigen::Vector3d::UnitZ(), o = Eigen::Vector3d::Zero();
    SurfaceObject floor;
    floor.material = &scene.floor.material;
    floor.texture_seed = HashCombine(scene.seed, 0x9100u);
    floor.triangles.push_back(MakeTriangle(p0, p1, p2, n, o, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()));
    floor.triangles.push_back(MakeTriangle(p0, p2, p3, n, o, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()));
    AddObject(std::move(floor));
  }

  // geomID k: boxes[k-1], 12 triangles; each face textured in its own (in-plane) axes.
  for (size_t k = 0; k < scene.boxes.size(); ++k) {
    const BoxSpec& b = scene.boxes[k];
    const auto c = b.AsBox().Corners();
    const double yaw = Deg2Rad(b.yaw);
    const Eigen::Vector3d ex(std::cos(yaw), std::sin(yaw), 0), ey(-std::sin(yaw), std::cos(yaw), 0),
        ez = Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d o(b.position.x(), b.position.y(), 0.0);
    SurfaceObject obj;
    obj.material = &b.material;
    obj.texture_seed = HashCombine(scene.seed, 0x9100u + k + 1);
    auto face = [&](int i0, int i1, int i2, int i3, const Eigen::Vector3d& n, const Eigen::Vector3d& u,
                    const Eigen::Vector3d& v) {
      obj.triangles.push_back(MakeTriangle(c[i0], c[i1], c[i2], n, o, u, v));
      obj.triangles.push_back(MakeTriangle(c[i0], c[i2], c[i3], n, o, u, v));
    };
    face(0, 3, 2, 1, -ez, ex, ey);  // bottom
    face(4, 5, 6, 7, ez, ex, ey);   // top
    face(0, 1, 5, 4, -ey, ex, ez);  // -y side
    face(1, 2, 6, 5, ex, ey, ez);   // +x side
    face(2, 3, 7, 6, ey, ex, ez);   // +y side
    face(3, 0, 4, 7, -ex, ey, ez);  // -x side
    AddObject(std::move(obj));
  }
  rtcCommitScene(scene_);
  ThrowOnError(device_, "rtcCommitScene");
}

void EmbreeScene::AddObject(SurfaceObject obj) {
  RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
  const size_t n = obj.triangles.size();
  auto* vb = static_cast<float*>(
      rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), 3 * n));
  auto* ib = static_cast<unsigned*>(
      rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), n));
  ThrowOnError(device_, "rtcSetNewGeometryBuffer");
  for (size_t i = 0; i < n; ++i) {
    const SurfaceTriangle& t = obj.triangles[i];
    const Eigen::Vector3d* v[3] = {&t.v0, &t.v1, &t.v2};
    for (int j = 0; j < 3; ++j) {
      for (int a = 0; a < 3; ++a) vb[9 * i + 3 * j + a] = static_cast<float>((*v[j])[a]);
      ib[3 * i + j] = static_cast<unsigned>(3 * i + j);
    }
  }
  rtcCommitGeometry(geom);
  const unsigned id = rtcAttachGeometry(scene_, geom);
  rtcReleaseGeometry(geom);
  if (id != objects_.size()) throw std::runtime_error("Embree assigned an unexpected geometry id");
  objects_.push_back(std::move(obj));
}

EmbreeScene::~EmbreeScene() {
  if (scene_) rtcReleaseScene(scene_);
  if (device_) rtcReleaseDevice(device_);
}

void EmbreeScene::Intersect(std::vector<RTCRayHit>& rays, bool coherent) const {
  if (rays.empty()) return;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  rtcIntersect1M(scene_, &ctx, rays.data(), static_cast<unsigned>(rays.size()), sizeof(RTCRayHit));
}

void EmbreeScene::Occluded(std::vector<RTCRay>& rays, bool coherent) const {
  if (rays.empty()) return;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  rtcOccluded1M(scene_, &ctx, rays.data(), static_cast<unsigned>(rays.size()), sizeof(RTCRay));
}

double EmbreeScene::ExactHitDistance(unsigned geom_id, unsigned prim_id, const Eigen::Vector3d& o,
                                     const Eigen::Vector3d& d) const {
  const SurfaceTriangle& t = Triangle(geom_id, prim_id);
  const double denom = t.normal.dot(d);
  if (std::abs(denom) < 1e-300) return std::numeric_limits<double>::infinity();
  return -(t.normal.dot(o) + t.plane_d) / denom;
}

}  // namespace stepover::render
