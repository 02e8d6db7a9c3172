#include "render/embree_scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>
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
                             const Eigen::Vector3d& normal) {
  SurfaceTriangle t;
  t.v0 = a, t.v1 = b, t.v2 = c;
  t.normal = normal.normalized();
  // The plane through the three vertices, averaged for robustness.
  t.plane_d = -t.normal.dot((a + b + c) / 3.0);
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

  // geomID 0: the floor, a quad of size_x x size_y on Z = 0, textured in world (X, Y)
  // (the default frame).
  {
    const double hx = scene.floor.size_x / 2, hy = scene.floor.size_y / 2;
    const Eigen::Vector3d c(scene.floor.center.x(), scene.floor.center.y(), 0.0);
    const Eigen::Vector3d p0 = c + Eigen::Vector3d(-hx, -hy, 0), p1 = c + Eigen::Vector3d(hx, -hy, 0),
                          p2 = c + Eigen::Vector3d(hx, hy, 0), p3 = c + Eigen::Vector3d(-hx, hy, 0);
    const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
    SurfaceObject floor;
    floor.material = &scene.floor.material;
    floor.texture_seed = HashCombine(scene.seed, 0x9100u);
    floor.triangles.push_back(MakeTriangle(p0, p1, p2, n));
    floor.triangles.push_back(MakeTriangle(p0, p2, p3, n));
    AddObject(std::move(floor));
  }

  // geomID k: boxes[k-1], 12 triangles; the frame is the box's footprint centre and axes,
  // so each face is textured in its own in-plane axes.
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
    obj.origin = o;
    obj.axes << ex, ey, ez;
    auto face = [&](int i0, int i1, int i2, int i3, const Eigen::Vector3d& n) {
      obj.triangles.push_back(MakeTriangle(c[i0], c[i1], c[i2], n));
      obj.triangles.push_back(MakeTriangle(c[i0], c[i2], c[i3], n));
    };
    face(0, 3, 2, 1, -ez);  // bottom: textured in (ex, ey)
    face(4, 5, 6, 7, ez);   // top: (ex, ey)
    face(0, 1, 5, 4, -ey);  // -y side: (ex, ez)
    face(1, 2, 6, 5, ex);   // +x side: (ey, ez)
    face(2, 3, 7, 6, ey);   // +y side: (ex, ez)
    face(3, 0, 4, 7, -ex);  // -x side: (ey, ez)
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
  if (first_triangle_.empty()) first_triangle_.push_back(0);
  first_triangle_.push_back(first_triangle_.back() + static_cast<unsigned>(n));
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

void RayStream::Resize(size_t n) {
  size_ = n;
  if (n <= org_x.size()) return;
  for (auto* a : {&org_x, &org_y, &org_z, &dir_x, &dir_y, &dir_z, &tfar, &ng_x, &ng_y, &ng_z, &u_, &v_}) a->resize(n);
  tnear_.resize(n, 0.0f), time_.resize(n, 0.0f);
  for (auto* a : {&geom_id, &prim_id, &inst_id_, &id_, &flags_}) a->resize(n, 0u);
  mask_.resize(n, ~0u);
}

namespace {
// Embree's Np streams want each array 16-byte aligned: glibc's malloc (std::vector) is.
RTCRayNp RayPointers(RayStream& r, std::vector<float>& tnear, std::vector<float>& time, std::vector<unsigned>& mask,
                     std::vector<unsigned>& id, std::vector<unsigned>& flags) {
  return RTCRayNp{r.org_x.data(), r.org_y.data(), r.org_z.data(), tnear.data(), r.dir_x.data(), r.dir_y.data(),
                  r.dir_z.data(), time.data(), r.tfar.data(), mask.data(), id.data(), flags.data()};
}
}  // namespace

void EmbreeScene::Log(bool intersect, const RayStream& rays) const {
  RecordedStream r{intersect, {}};
  const size_t n = rays.size();
  r.rays.Resize(n);
  for (auto m : {&RayStream::org_x, &RayStream::org_y, &RayStream::org_z, &RayStream::dir_x, &RayStream::dir_y,
                 &RayStream::dir_z, &RayStream::tfar})
    std::copy_n((rays.*m).begin(), n, (r.rays.*m).begin());
  static std::mutex mu;
  std::lock_guard<std::mutex> lock(mu);
  log_->push_back(std::move(r));
}

void EmbreeScene::Intersect(RayStream& rays, bool coherent) const {
  if (rays.size() == 0) return;
  if (log_) Log(true, rays);
  // Embree writes the hit fields of hits only: a miss keeps geom_id invalid and prim_id 0.
  std::fill(rays.geom_id.begin(), rays.geom_id.begin() + rays.size(), RTC_INVALID_GEOMETRY_ID);
  std::fill(rays.prim_id.begin(), rays.prim_id.begin() + rays.size(), 0u);
  RTCRayHitNp rh;
  rh.ray = RayPointers(rays, rays.tnear_, rays.time_, rays.mask_, rays.id_, rays.flags_);
  rh.hit.Ng_x = rays.ng_x.data(), rh.hit.Ng_y = rays.ng_y.data(), rh.hit.Ng_z = rays.ng_z.data();
  rh.hit.u = rays.u_.data(), rh.hit.v = rays.v_.data();
  rh.hit.primID = rays.prim_id.data(), rh.hit.geomID = rays.geom_id.data(), rh.hit.instID[0] = rays.inst_id_.data();
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  rtcIntersectNp(scene_, &ctx, &rh, static_cast<unsigned>(rays.size()));
}

void EmbreeScene::Occluded(RayStream& rays, bool coherent) const {
  if (rays.size() == 0) return;
  if (log_) Log(false, rays);
  RTCRayNp r = RayPointers(rays, rays.tnear_, rays.time_, rays.mask_, rays.id_, rays.flags_);
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  rtcOccludedNp(scene_, &ctx, &r, static_cast<unsigned>(rays.size()));
}

double EmbreeScene::ExactHitDistance(unsigned geom_id, unsigned prim_id, const Eigen::Vector3d& o,
                                     const Eigen::Vector3d& d) const {
  const SurfaceTriangle& t = Triangle(geom_id, prim_id);
  const double denom = t.normal.dot(d);
  if (std::abs(denom) < 1e-300) return std::numeric_limits<double>::infinity();
  return -(t.normal.dot(o) + t.plane_d) / denom;
}

}  // namespace stepover::render
