#include "render/renderer.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/progress.h"
#include "render/random.h"
#include "render/textures.h"

namespace stepover::render {
namespace {

constexpr double kInvPi = 1.0 / kPi;
constexpr float kInf = std::numeric_limits<float>::infinity();
// Shadow rays start this far off the surface (m): far above float round-off at the
// scene's size (a few metres), far below anything visible.
constexpr double kSurfaceOffset = 1e-5;
// Random-stream domains, so that no two uses of the generator share a key.
constexpr uint64_t kPixelSamples = 0x5a3d1e;

void InitRay(RTCRay& r, const Eigen::Vector3d& o, const Eigen::Vector3d& d, float tfar) {
  r.org_x = static_cast<float>(o.x()), r.org_y = static_cast<float>(o.y()), r.org_z = static_cast<float>(o.z());
  r.dir_x = static_cast<float>(d.x()), r.dir_y = static_cast<float>(d.y()), r.dir_z = static_cast<float>(d.z());
  r.tnear = 0.0f;
  r.tfar = tfar;
  r.time = 0.0f;
  r.mask = 0xFFFFFFFFu;
  r.id = 0;
  r.flags = 0;
}

void InitRayHit(RTCRayHit& rh, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  InitRay(rh.ray, o, d, kInf);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

// An orthonormal pair perpendicular to unit `w`.
void Basis(const Eigen::Vector3d& w, Eigen::Vector3d& a, Eigen::Vector3d& b) {
  a = (std::abs(w.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY()).cross(w).normalized();
  b = w.cross(a);
}

}  // namespace

int Renderer::TileCount() const {
  const int t = std::max(1, scene_.render.tile);
  return ((scene_.camera.width + t - 1) / t) * ((scene_.camera.height + t - 1) / t);
}

EyeImages Renderer::RenderEye(const Pose& pose, int eye, Progress* progress) const {
  const CameraSpec& cam = scene_.camera;
  EyeImages out;
  out.radiance.create(cam.height, cam.width, CV_32FC3);
  out.depth.create(cam.height, cam.width, CV_32FC1);
  out.mask.create(cam.height, cam.width, CV_16UC1);
  out.points.create(cam.height, cam.width, CV_64FC3);
  const int t = std::max(1, scene_.render.tile);
  const int tiles_x = (cam.width + t - 1) / t, tiles_y = (cam.height + t - 1) / t;
  std::atomic<long> shadow{0};
  tbb::parallel_for(tbb::blocked_range<int>(0, tiles_x * tiles_y, 1), [&](const tbb::blocked_range<int>& r) {
    for (int i = r.begin(); i != r.end(); ++i) {
      const int x0 = (i % tiles_x) * t, y0 = (i / tiles_x) * t;
      shadow += RenderTile(pose, eye, x0, y0, std::min(cam.width, x0 + t), std::min(cam.height, y0 + t), out);
      if (progress) progress->Add(1);
    }
  });
  // Ray counts (for benchmarks): pixel-centre rays + samples, and shadow rays cast.
  const int grid = static_cast<int>(std::ceil(std::sqrt(std::max(1, scene_.render.spp)) - 1e-9));
  out.primary_rays = static_cast<long>(cam.width) * cam.height * (1 + grid * grid);
  out.shadow_rays = shadow.load();
  return out;
}

long Renderer::RenderTile(const Pose& pose, int eye, int x0, int y0, int x1, int y1, EyeImages& out) const {
  const CameraSpec& cam = scene_.camera;
  const int w = x1 - x0, h = y1 - y0;
  const Eigen::Vector3d C = pose.t;

  // 1. Ground truth: the ray through each pixel's centre, distance recomputed in
  //    double against the plane of the triangle Embree hit.
  // Per-thread buffers, reused from tile to tile (every element is overwritten).
  thread_local std::vector<RTCRayHit> rays;
  thread_local std::vector<cv::Vec3d> albedo, sample_radiance;
  thread_local std::vector<RTCRay> shadows;
  thread_local std::vector<float> cosines;
  thread_local std::vector<int> owner;
  rays.resize(static_cast<size_t>(w) * h);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x)
      InitRayHit(rays[(y - y0) * w + (x - x0)], C, pose.R * PixelDirection(cam, x, y));
  embree_.Intersect(rays, true);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      const RTCRayHit& rh = rays[(y - y0) * w + (x - x0)];
      float& depth = out.depth.at<float>(y, x);
      uint16_t& id = out.mask.at<uint16_t>(y, x);
      cv::Vec3d& p = out.points.at<cv::Vec3d>(y, x);
      if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
        depth = kInf, id = 65535, p = cv::Vec3d(nan, nan, nan);
        continue;
      }
      // The direction's camera-frame z is 1, so the ray parameter is Z itself.
      const Eigen::Vector3d d = pose.R * PixelDirection(cam, x, y);
      const double z = embree_.ExactHitDistance(rh.hit.geomID, rh.hit.primID, C, d);
      const Eigen::Vector3d P = C + z * d;
      depth = static_cast<float>(z);
      id = static_cast<uint16_t>(rh.hit.geomID);
      p = cv::Vec3d(P.x(), P.y(), P.z());
    }
  }

  // 2. Antialiasing: a grid x grid stratified, jittered pattern per pixel.
  const int grid = static_cast<int>(std::ceil(std::sqrt(std::max(1, scene_.render.spp)) - 1e-9));
  const int spp = grid * grid;
  rays.resize(static_cast<size_t>(w) * h * spp);
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      RandomStream rng(scene_.seed, kPixelSamples + eye, x, y);
      RTCRayHit* px = &rays[((y - y0) * w + (x - x0)) * spp];
      for (int s = 0; s < spp; ++s) {
        const double jx = ((s % grid) + rng.Uniform()) / grid, jy = ((s / grid) + rng.Uniform()) / grid;
        // Pixel (x, y) covers [x - 0.5, x + 0.5] x [y - 0.5, y + 0.5].
        InitRayHit(px[s], C, pose.R * PixelDirection(cam, x - 0.5 + jx, y - 0.5 + jy));
      }
    }
  }
  embree_.Intersect(rays, true);

  // 3. Shading: one stream of shadow rays towards the sun's disc for the whole tile.
  const bool sun = scene_.has_sun && scene_.sun.irradiance > 0;
  const Eigen::Vector3d L = scene_.sun.Direction();
  Eigen::Vector3d La, Lb;
  Basis(L, La, Lb);
  const double disc = std::tan(Deg2Rad(scene_.sun.angular_diameter) / 2);
  const int nshadow = disc > 0 ? std::max(1, scene_.render.shadow_rays) : 1;
  // Vogel's spiral: nshadow points with equal area each, uniform over the unit disc.
  thread_local std::vector<std::array<double, 2>> spiral;
  spiral.resize(nshadow);
  for (int k = 0; k < nshadow; ++k) {
    const double r = std::sqrt((k + 0.5) / nshadow), phi = k * 2.399963229728653;  // golden angle
    spiral[k] = {r * std::cos(phi), r * std::sin(phi)};
  }
  const cv::Vec3d sun_rgb = scene_.sun.color * scene_.sun.irradiance * kInvPi;
  const cv::Vec3d amb_rgb = scene_.ambient.color * scene_.ambient.radiance;

  albedo.resize(rays.size());
  sample_radiance.resize(rays.size());
  shadows.clear();
  cosines.clear();
  owner.clear();
  for (size_t i = 0; i < rays.size(); ++i) {
    const RTCRayHit& rh = rays[i];
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
      sample_radiance[i] = amb_rgb;  // the sky
      continue;
    }
    const SurfaceObject& obj = embree_.objects()[rh.hit.geomID];
    const SurfaceTriangle& tri = obj.triangles[rh.hit.primID];
    const Eigen::Vector3d d(rh.ray.dir_x, rh.ray.dir_y, rh.ray.dir_z);
    const double tt = embree_.ExactHitDistance(rh.hit.geomID, rh.hit.primID, C, d);
    const Eigen::Vector3d P = C + tt * d;
    Eigen::Vector3d n = tri.normal;
    if (n.dot(d) > 0) n = -n;  // seen from behind (e.g. a camera inside a box)
    const Eigen::Vector3d q = P - tri.uv_origin;
    // The pixel's footprint on the surface: distance / f, stretched by the slant
    // (capped at 5x so grazing floors keep some detail).
    const double dn = d.norm();
    const double slant = std::max(0.2, std::abs(n.dot(d)) / dn);
    const double footprint = tt * dn / (std::min(cam.fx, cam.fy) * slant);
    const cv::Vec3d tex =
        EvaluateTexture(obj.material->texture, obj.texture_seed, q.dot(tri.u_axis), q.dot(tri.v_axis), footprint);
    const cv::Vec3d& c = obj.material->color;
    albedo[i] = cv::Vec3d(c[0] * tex[0], c[1] * tex[1], c[2] * tex[2]);
    sample_radiance[i] = cv::Vec3d(albedo[i][0] * amb_rgb[0], albedo[i][1] * amb_rgb[1], albedo[i][2] * amb_rgb[2]);
    if (!sun) continue;
    const size_t pixel = i / spp;
    const int sx = x0 + static_cast<int>(pixel % w), sy = y0 + static_cast<int>(pixel / w);
    RandomStream rng(scene_.seed, kPixelSamples + 16 + eye, sx, sy, i % spp);
    const Eigen::Vector3d org = P + n * kSurfaceOffset;
    // The sun's disc (tangent-plane approximation; it is < 1 deg wide): the
    // stratified spiral points, turned by a random angle per sample.
    const double turn = 2 * kPi * rng.Uniform(), ct = std::cos(turn), st = std::sin(turn);
    for (int k = 0; k < nshadow; ++k) {
      Eigen::Vector3d l = L;
      if (disc > 0) {
        const double a = ct * spiral[k][0] - st * spiral[k][1], b = st * spiral[k][0] + ct * spiral[k][1];
        l = (L + disc * a * La + disc * b * Lb).normalized();
      }
      const double cosi = n.dot(l);
      if (cosi <= 0) continue;
      shadows.emplace_back();
      InitRay(shadows.back(), org, l, kInf);
      cosines.push_back(static_cast<float>(cosi));
      owner.push_back(static_cast<int>(i));
    }
  }
  // Sun rays of one tile share (nearly) one direction and nearby origins: coherent.
  embree_.Occluded(shadows, true);
  for (size_t k = 0; k < shadows.size(); ++k) {
    if (shadows[k].tfar < 0) continue;  // Embree sets tfar = -inf for occluded rays
    const int i = owner[k];
    const double wgt = cosines[k] / nshadow;
    for (int ch = 0; ch < 3; ++ch) sample_radiance[i][ch] += albedo[i][ch] * sun_rgb[ch] * wgt;
  }

  // 4. The pixel value: the mean of its samples (box filter), stored BGR.
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      const size_t base = static_cast<size_t>((y - y0) * w + (x - x0)) * spp;
      cv::Vec3d sum(0, 0, 0);
      for (int s = 0; s < spp; ++s) sum += sample_radiance[base + s];
      sum /= spp;
      out.radiance.at<cv::Vec3f>(y, x) = cv::Vec3f(static_cast<float>(sum[2]), static_cast<float>(sum[1]),
                                                   static_cast<float>(sum[0]));
    }
  }
  return static_cast<long>(shadows.size());
}

cv::Mat Renderer::OcclusionMask(const cv::Mat& points, const Pose& other) const {
  const CameraSpec& cam = scene_.camera;
  cv::Mat occ(points.rows, points.cols, CV_8UC1, cv::Scalar(0));
  tbb::parallel_for(tbb::blocked_range<int>(0, points.rows, 8), [&](const tbb::blocked_range<int>& r) {
    std::vector<RTCRay> rays;
    std::vector<int> where;
    for (int y = r.begin(); y != r.end(); ++y) {
      for (int x = 0; x < points.cols; ++x) {
        const cv::Vec3d& p = points.at<cv::Vec3d>(y, x);
        if (std::isnan(p[0])) continue;
        const Eigen::Vector3d P(p[0], p[1], p[2]);
        const Eigen::Vector3d Xc = other.ToCamera(P);
        // Outside the other image ([-0.5, W - 0.5] x [-0.5, H - 0.5]) or behind it.
        const double u = cam.fx * Xc.x() / Xc.z() + cam.cx, v = cam.fy * Xc.y() / Xc.z() + cam.cy;
        if (Xc.z() <= 0 || u < -0.5 || u > cam.width - 0.5 || v < -0.5 || v > cam.height - 0.5) {
          occ.at<uint8_t>(y, x) = 255;
          continue;
        }
        // The segment from the other optical centre to the point, stopped just short of it.
        rays.emplace_back();
        InitRay(rays.back(), other.t, P - other.t, static_cast<float>(1.0 - 1e-5));
        where.push_back(y * points.cols + x);
      }
    }
    embree_.Occluded(rays, true);
    for (size_t k = 0; k < rays.size(); ++k)
      if (rays[k].tfar < 0) occ.at<uint8_t>(where[k] / points.cols, where[k] % points.cols) = 255;
  });
  return occ;
}

}  // namespace stepover::render
