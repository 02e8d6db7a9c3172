#include "render/renderer.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/progress.h"
#include "render/random.h"
#include "render/simd.h"
#include "render/textures.h"

namespace stepover::render {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
// Shadow rays start this far off the surface (m): far above float round-off at the
// scene's size (a few metres), far below anything visible.
constexpr float kSurfaceOffset = 1e-5f;
// Random-number domains, so that no two uses of the seed share a key.
constexpr uint64_t kPixelSamples = 0x5a3d1e, kSunSamples = 0x5a3d1e + 16;
constexpr float kGoldenTurn = 0.381966011f;  // the golden angle, in turns

// An orthonormal pair perpendicular to unit `w`.
void Basis(const Eigen::Vector3d& w, Eigen::Vector3d& a, Eigen::Vector3d& b) {
  a = (std::abs(w.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY()).cross(w).normalized();
  b = w.cross(a);
}

// Directions of the rays through pixel positions (x, y): a x + b y + c (camera to world).
struct DirectionMap {
  float ax, ay, az, bx, by, bz, cx, cy, cz;
};

// One thread's working arrays, reused from tile to tile (each tile overwrites what it reads).
struct Scratch {
  RayStream centre, samples, shadows, occlusion;
  // Per pixel (index yy * w + xx): centre, keys, ground truth, occlusion.
  std::vector<float> cx, cy, depth, seg_x, seg_y, seg_z;
  std::vector<uint32_t> pixel_key, sun_key;
  std::vector<uint16_t> id;
  std::vector<uint8_t> outside;
  // Per sample (index s * n + pixel, n pixels): position in the image, hit point, the
  // normal facing the ray, surface coordinates, footprint, object (sky = objects().size()),
  // albedo, radiance.
  std::vector<float> sx, sy, px, py, pz, nx, ny, nz, fp, ar, ag, ab, lr, lg, lb;
  std::vector<float> u, v;
  std::vector<int> object;
  std::vector<uint8_t> seen;  // per object: in the tile
  // Per sample and sun point (index k * ns + sample): direction and cosine.
  std::vector<float> lx, ly, lz, cosine;
  // One object's texture at every sample.
  std::vector<float> tr, tg, tb;
};

template <typename T>
inline T* Grow(std::vector<T>& v, size_t n) {
  if (v.size() < n) v.resize(n);
  return v.data();
}

STEPOVER_VECTORISE void PixelRays(const DirectionMap& m, float ox, float oy, float oz, int n, const float* __restrict x,
                                  const float* __restrict y, float* __restrict rox, float* __restrict roy,
                                  float* __restrict roz, float* __restrict rdx, float* __restrict rdy,
                                  float* __restrict rdz, float* __restrict tfar) {
  for (int i = 0; i < n; ++i) {
    rox[i] = ox, roy[i] = oy, roz[i] = oz;
    rdx[i] = m.ax * x[i] + m.bx * y[i] + m.cx;
    rdy[i] = m.ay * x[i] + m.by * y[i] + m.cy;
    rdz[i] = m.az * x[i] + m.bz * y[i] + m.cz;
    tfar[i] = kInf;
  }
}

// Sample positions: sample s of pixel i at its centre (cx, cy) - 0.5 + (stratum + jitter) / grid.
STEPOVER_VECTORISE void Jitter(int n, int grid, const float* __restrict cx, const float* __restrict cy,
                               const uint32_t* __restrict key, float* __restrict sx, float* __restrict sy) {
  const float inv = 1.0f / float(grid);
  for (int s = 0; s < grid * grid; ++s) {
    const float gx = float(s % grid), gy = float(s / grid);
    float* __restrict ox = sx + s * n;
    float* __restrict oy = sy + s * n;
    for (int i = 0; i < n; ++i) {
      // Pixel (x, y) covers [x - 0.5, x + 0.5] x [y - 0.5, y + 0.5].
      ox[i] = cx[i] - 0.5f + (gx + UnitFloat(Hash32(key[i], 2 * s))) * inv;
      oy[i] = cy[i] - 0.5f + (gy + UnitFloat(Hash32(key[i], 2 * s + 1))) * inv;
    }
  }
}

}  // namespace

// Per triangle (EmbreeScene::TriangleIndex): the ground truth's planes.
struct Renderer::Triangles {
  std::vector<int> first;             // per object: its first triangle
  std::vector<double> gx, gy, gz, gd;  // the plane n . X + d = 0 in double
};

namespace {

// Ground truth at the pixel centres (x, y) whose rays hit (geom, prim): Z exactly (the
// ray parameter against the hit triangle's plane in double; the direction's camera z
// is 1, so the parameter is Z), the instance id and, with `other`, the occlusion test's
// set-up: 255 in `outside` where the point projects outside the other image or behind
// it, else the segment from the other centre to the point (seg).
struct Other {
  bool on = false;
  double r[9] = {}, t[3] = {};  // world to camera: X_c = R^T (X - t), row-major R^T
  double fx = 0, fy = 0, cx = 0, cy = 0, umax = 0, vmax = 0;
};
STEPOVER_VECTORISE void GroundTruth(int n, const float* __restrict x, const float* __restrict y,
                                    const unsigned* __restrict geom, const unsigned* __restrict prim,
                                    const int* __restrict first, const double* __restrict numerator,
                                    const double* __restrict gx, const double* __restrict gy,
                                    const double* __restrict gz, const double* da, const double* db,
                                    const double* dc, const double* origin, const Other& other,
                                    float* __restrict depth, uint16_t* __restrict id, uint8_t* __restrict outside,
                                    float* __restrict seg_x, float* __restrict seg_y, float* __restrict seg_z) {
  const Other o = other;  // a local copy: its fields are loop invariants
  const double ax = da[0], ay = da[1], az = da[2], bx = db[0], by = db[1], bz = db[2], cx0 = dc[0], cy0 = dc[1],
               cz0 = dc[2], ox = origin[0], oy = origin[1], oz = origin[2];
  for (int i = 0; i < n; ++i) {
    // Loads stay unconditional (a miss reads object 0's tables; its prim is 0, see
    // EmbreeScene::Intersect), else the compiler masks them and may not vectorise.
    const bool hit = geom[i] != RTC_INVALID_GEOMETRY_ID;
    const int k = first[std::max(static_cast<int>(geom[i]), 0)] + static_cast<int>(prim[i]);  // invalid = -1
    const double dx = ax * x[i] + bx * y[i] + cx0, dy = ay * x[i] + by * y[i] + cy0, dz = az * x[i] + bz * y[i] + cz0;
    const double z = numerator[k] / (gx[k] * dx + gy[k] * dy + gz[k] * dz);
    depth[i] = hit ? static_cast<float>(z) : kInf;
    id[i] = hit ? static_cast<uint16_t>(geom[i]) : uint16_t{65535};
    // The point, in the other camera ([-0.5, W - 0.5] x [-0.5, H - 0.5] is inside).
    const double qx = ox + z * dx - o.t[0], qy = oy + z * dy - o.t[1], qz = oz + z * dz - o.t[2];
    const double cx = o.r[0] * qx + o.r[1] * qy + o.r[2] * qz;
    const double cy = o.r[3] * qx + o.r[4] * qy + o.r[5] * qz;
    const double cz = o.r[6] * qx + o.r[7] * qy + o.r[8] * qz;
    const double u = o.fx * cx / cz + o.cx, v = o.fy * cy / cz + o.cy;
    const bool out = (cz <= 0) | (u < -0.5) | (u > o.umax) | (v < -0.5) | (v > o.vmax);
    outside[i] = hit && out ? 255 : 0;
    seg_x[i] = static_cast<float>(qx), seg_y[i] = static_cast<float>(qy), seg_z[i] = static_cast<float>(qz);
  }
}

// Surface points of the sample rays: the hit point, the unit normal facing the ray (from
// Embree's geometric normal: no per-triangle lookups), and the pixel footprint (distance
// / f, stretched by the slant, capped at 5x so that grazing floors keep some detail).
// Misses get object `sky` and a vast footprint (harmless to any texture, see step 4).
STEPOVER_VECTORISE void SurfacePoints(int ns, int sky, float ox, float oy, float oz, float inv_f,
                                      const unsigned* __restrict geom, const float* __restrict tfar,
                                      const float* __restrict rdx, const float* __restrict rdy,
                                      const float* __restrict rdz, const float* __restrict ngx,
                                      const float* __restrict ngy, const float* __restrict ngz,
                                      float* __restrict px, float* __restrict py, float* __restrict pz,
                                      float* __restrict nx, float* __restrict ny, float* __restrict nz,
                                      float* __restrict fp, int* __restrict object) {
  for (int j = 0; j < ns; ++j) {
    const bool hit = geom[j] != RTC_INVALID_GEOMETRY_ID;
    // A miss's t is inf: its point and normal are garbage that nothing reads.
    const float t = hit ? tfar[j] : 0.0f, dx = rdx[j], dy = rdy[j], dz = rdz[j];
    px[j] = ox + t * dx, py[j] = oy + t * dy, pz[j] = oz + t * dz;
    const float gx = ngx[j], gy = ngy[j], gz = ngz[j];
    const float gd = gx * dx + gy * dy + gz * dz;
    // Unit, and turned to face the ray (e.g. a camera inside a box sees faces from behind).
    const float scale = (gd > 0 ? -1.0f : 1.0f) / std::sqrt(gx * gx + gy * gy + gz * gz + 1e-30f);
    nx[j] = gx * scale, ny[j] = gy * scale, nz[j] = gz * scale;
    const float dn = std::sqrt(dx * dx + dy * dy + dz * dz);
    const float slant = std::max(0.2f, std::abs(gd * scale) / dn);
    fp[j] = hit ? t * dn * inv_f / slant : 1e30f;
    object[j] = hit ? static_cast<int>(geom[j]) : sky;
  }
}

// Surface coordinates of the samples on one object (SurfaceObject's frame): the point's
// coordinates along the two frame axes in the face's plane, the axis most along the normal
// dropped. (Every sample gets some; only the object's own are used.)
struct ObjectFrame {
  float o[3], a[3][3];  // origin, axes
};
STEPOVER_VECTORISE void FaceCoordinates(int ns, const ObjectFrame& f, const float* __restrict px,
                                        const float* __restrict py, const float* __restrict pz,
                                        const float* __restrict nx, const float* __restrict ny,
                                        const float* __restrict nz, float* __restrict u, float* __restrict v) {
  const float ox = f.o[0], oy = f.o[1], oz = f.o[2];
  const float ax = f.a[0][0], ay = f.a[0][1], az = f.a[0][2], bx = f.a[1][0], by = f.a[1][1], bz = f.a[1][2],
              cx = f.a[2][0], cy = f.a[2][1], cz = f.a[2][2];
  for (int j = 0; j < ns; ++j) {
    const float x = px[j] - ox, y = py[j] - oy, z = pz[j] - oz;
    const float ca = x * ax + y * ay + z * az, cb = x * bx + y * by + z * bz, cc = x * cx + y * cy + z * cz;
    const float na = std::abs(nx[j] * ax + ny[j] * ay + nz[j] * az), nb = std::abs(nx[j] * bx + ny[j] * by + nz[j] * bz),
                nc = std::abs(nx[j] * cx + ny[j] * cy + nz[j] * cz);
    const bool drop_a = (na >= nb) & (na >= nc), drop_c = !drop_a & (nc >= nb);
    u[j] = drop_a ? cb : ca;  // (b, c) when a is dropped, else (a, b) or (a, c)
    v[j] = drop_a ? cc : (drop_c ? cb : cc);
  }
}

// Ambient light: L = albedo * L_amb c_amb (the sky's samples have albedo 1: they see L_amb c_amb).
STEPOVER_VECTORISE void Ambient(int ns, float r, float g, float b, const float* __restrict ar,
                                const float* __restrict ag, const float* __restrict ab, float* __restrict lr,
                                float* __restrict lg, float* __restrict lb) {
  for (int j = 0; j < ns; ++j) lr[j] = r * ar[j], lg[j] = g * ag[j], lb[j] = b * ab[j];
}

// The sun's points for the samples: sample s casts k rays (k = points per sample) towards
// the k equal-area rings of a Vogel spiral over the disc, each point jittered within its
// ring, the spiral turned at random per sample and pass (uniform over the disc: the
// pixel's estimate is unbiased). A point is a direction l = L + disc (a, b) in the sun's
// plane, normalised; with it, the cosine with the sample's normal.
struct Sun {
  float L[3], a[3], b[3];  // direction, and the disc's axes scaled by its radius
};
// One slice: sample s of n pixels, their point `ring` of `rings`.
STEPOVER_VECTORISE void SunPoints(int n, const Sun& sun, int s, int ring, int rings, uint32_t salt,
                                  const uint32_t* __restrict key, const float* __restrict nx,
                                  const float* __restrict ny, const float* __restrict nz, float* __restrict lx,
                                  float* __restrict ly, float* __restrict lz, float* __restrict cosine) {
  const float inv_rings = 1.0f / float(rings);
  const float Lx = sun.L[0], Ly = sun.L[1], Lz = sun.L[2], ax = sun.a[0], ay = sun.a[1], az = sun.a[2],
              bx = sun.b[0], by = sun.b[1], bz = sun.b[2];
  const uint32_t turn_dim = 2 * static_cast<uint32_t>(s), jitter_dim = 4096 + static_cast<uint32_t>(s * rings + ring);
  for (int i = 0; i < n; ++i) {
    const uint32_t pass = key[i] ^ salt;
    const float radius = std::sqrt((float(ring) + UnitFloat(Hash32(pass, jitter_dim))) * inv_rings);
    float c, sn;
    simd::CosSin2Pi(UnitFloat(Hash32(pass, turn_dim)) + float(ring) * kGoldenTurn, &c, &sn);
    c *= radius, sn *= radius;
    float x = Lx + c * ax + sn * bx, y = Ly + c * ay + sn * by, z = Lz + c * az + sn * bz;
    const float inv_len = 1.0f / std::sqrt(x * x + y * y + z * z);
    x *= inv_len, y *= inv_len, z *= inv_len;
    lx[i] = x, ly[i] = y, lz[i] = z;
    cosine[i] = nx[i] * x + ny[i] * y + nz[i] * z;
  }
}

// Whether the shadow rays disagree: one got through (tfar inf), another was blocked
// (-inf; inactive rays hold -1).
STEPOVER_VECTORISE bool ShadowEdge(int ns, const float* __restrict tfar) {
  int lit = 0, blocked = 0;
  for (int j = 0; j < ns; ++j) lit += tfar[j] > 0 ? 1 : 0, blocked += tfar[j] < -1.0f ? 1 : 0;
  return lit > 0 && blocked > 0;
}

// sum[i] += add[i].
STEPOVER_VECTORISE void Accumulate(int n, const float* __restrict add, float* __restrict sum) {
  for (int i = 0; i < n; ++i) sum[i] += add[i];
}

// Albedo of object o's samples: its colour times its texture (t, evaluated at every sample).
STEPOVER_VECTORISE void ObjectAlbedo(int ns, int o, float cr, float cg, float cb, const int* __restrict object,
                                     const float* __restrict tr, const float* __restrict tg,
                                     const float* __restrict tb, float* __restrict ar, float* __restrict ag,
                                     float* __restrict ab) {
  for (int j = 0; j < ns; ++j) {
    const bool mine = object[j] == o;
    ar[j] = mine ? cr * tr[j] : ar[j], ag[j] = mine ? cg * tg[j] : ag[j], ab[j] = mine ? cb * tb[j] : ab[j];
  }
}

// The stream of shadow rays of one sun point per sample (index j), from just off the
// surface towards l; inactive (tfar -1 < tnear 0: Embree skips it) where the sample
// sees the sky or faces away from l. Returns the active count.
STEPOVER_VECTORISE int ShadowRays(int ns, int sky, const int* __restrict object, const float* __restrict px,
                                  const float* __restrict py, const float* __restrict pz,
                                  const float* __restrict nx, const float* __restrict ny,
                                  const float* __restrict nz, const float* __restrict lx,
                                  const float* __restrict ly, const float* __restrict lz,
                                  const float* __restrict cosine, float* __restrict rox, float* __restrict roy,
                                  float* __restrict roz, float* __restrict rdx, float* __restrict rdy,
                                  float* __restrict rdz, float* __restrict tfar) {
  int active = 0;
  for (int j = 0; j < ns; ++j) {
    const bool cast = (object[j] != sky) & (cosine[j] > 0);
    rox[j] = px[j] + kSurfaceOffset * nx[j], roy[j] = py[j] + kSurfaceOffset * ny[j];
    roz[j] = pz[j] + kSurfaceOffset * nz[j];
    rdx[j] = lx[j], rdy[j] = ly[j], rdz[j] = lz[j];
    tfar[j] = cast ? kInf : -1.0f;
    active += cast ? 1 : 0;
  }
  return active;
}

// Sunlight where a shadow ray got through (tfar still inf; blocked: -inf; inactive: -1):
// L += albedo E c / pi * cos / k.
STEPOVER_VECTORISE void SunLight(int ns, float sr, float sg, float sb, float inv_k, const float* __restrict tfar,
                                 const float* __restrict cosine, const float* __restrict ar,
                                 const float* __restrict ag, const float* __restrict ab, float* __restrict lr,
                                 float* __restrict lg, float* __restrict lb) {
  for (int j = 0; j < ns; ++j) {
    const float w = tfar[j] > 0 ? cosine[j] * inv_k : 0.0f;
    lr[j] += ar[j] * sr * w, lg[j] += ag[j] * sg * w, lb[j] += ab[j] * sb * w;
  }
}

// The occlusion mask's rays: from the other optical centre t along seg (to the point,
// stopped just short of it) where the pixel hit something that projects inside the
// other image; inactive elsewhere. Returns the active count.
STEPOVER_VECTORISE int OcclusionRays(int n, float tx, float ty, float tz, const unsigned* __restrict geom,
                                     const uint8_t* __restrict outside, const float* __restrict sx,
                                     const float* __restrict sy, const float* __restrict sz,
                                     float* __restrict rox, float* __restrict roy, float* __restrict roz,
                                     float* __restrict rdx, float* __restrict rdy, float* __restrict rdz,
                                     float* __restrict tfar) {
  int active = 0;
  for (int i = 0; i < n; ++i) {
    const bool cast = (geom[i] != RTC_INVALID_GEOMETRY_ID) & (outside[i] == 0);
    rox[i] = tx, roy[i] = ty, roz[i] = tz, rdx[i] = sx[i], rdy[i] = sy[i], rdz[i] = sz[i];
    tfar[i] = cast ? 1.0f - 1e-5f : -1.0f;
    active += cast ? 1 : 0;
  }
  return active;
}

// 255 where outside, or where the occlusion ray was blocked (tfar = -inf; inactive: -1).
STEPOVER_VECTORISE void Occluded(int n, const float* __restrict tfar, uint8_t* __restrict outside) {
  for (int i = 0; i < n; ++i) outside[i] = ((outside[i] != 0) | (tfar[i] < -1.0f)) ? 255 : 0;
}

// The pixel values from their sums over the samples, BGR.
// (The sums are in sample 0's arrays: see RenderTile.)
STEPOVER_VECTORISE void PixelMeans(int n, int spp, const float* __restrict r, const float* __restrict g,
                                   const float* __restrict b, float* __restrict bgr) {
  const float inv = 1.0f / float(spp);
  for (int i = 0; i < n; ++i) bgr[3 * i] = b[i] * inv, bgr[3 * i + 1] = g[i] * inv, bgr[3 * i + 2] = r[i] * inv;
}

}  // namespace

// One eye's constants.
struct Renderer::Eye {
  Pose pose;
  int eye = 0;
  DirectionMap dir;                   // float, for the sample rays
  double da[3], db[3], dc[3];         // the same in double, for the ground truth
  std::vector<double> hit_numerator;  // per triangle: -(n . C + d); the exact hit's t = this / (n . dir)
  Other other;                        // the camera the occlusion mask is for (other.on)
  uint32_t pixel_key = 0, sun_key = 0;
  bool sun = false;
  Sun sun_points;
  float sun_rgb[3], amb_rgb[3];  // E c / pi, L c
};

Renderer::Renderer(const Scene& scene, const EmbreeScene& embree)
    : scene_(scene), embree_(embree) {
  grid_ = static_cast<int>(std::ceil(std::sqrt(std::max(1, scene.render.spp)) - 1e-9));
  const bool disc = scene.sun.angular_diameter > 0;
  penumbra_rays_ = disc ? std::max(1, scene.render.shadow_rays) : 1;
  auto tables = std::make_shared<Triangles>();
  Triangles& t = *tables;
  const unsigned n = embree.TriangleCount();
  for (auto* a : {&t.gx, &t.gy, &t.gz, &t.gd}) a->resize(n);
  for (unsigned g = 0; g < embree.objects().size(); ++g) {
    t.first.push_back(static_cast<int>(embree.TriangleIndex(g, 0)));
    const auto& tris = embree.objects()[g].triangles;
    for (unsigned p = 0; p < tris.size(); ++p) {
      const SurfaceTriangle& tri = tris[p];
      const unsigned k = embree.TriangleIndex(g, p);
      t.gx[k] = tri.normal.x(), t.gy[k] = tri.normal.y(), t.gz[k] = tri.normal.z(), t.gd[k] = tri.plane_d;
    }
  }
  tri_ = std::move(tables);
}

int Renderer::TileCount() const {
  const int t = std::max(1, scene_.render.tile);
  return ((scene_.camera.width + t - 1) / t) * ((scene_.camera.height + t - 1) / t);
}

EyeImages Renderer::RenderEye(const Pose& pose, int eye, const Pose* hidden_from, Progress* progress) const {
  const CameraSpec& cam = scene_.camera;
  Eye e;
  e.pose = pose;
  e.eye = eye;
  // d(x, y) = R ((x - cx) / fx, (y - cy) / fy, 1) = da x + db y + dc.
  const Eigen::Vector3d da = pose.R.col(0) / cam.fx, db = pose.R.col(1) / cam.fy,
                        dc = pose.R.col(2) - da * cam.cx - db * cam.cy;
  for (int a = 0; a < 3; ++a) e.da[a] = da[a], e.db[a] = db[a], e.dc[a] = dc[a];
  e.dir = {float(da.x()), float(da.y()), float(da.z()), float(db.x()), float(db.y()),
           float(db.z()), float(dc.x()), float(dc.y()), float(dc.z())};
  const Triangles& t = *tri_;
  e.hit_numerator.resize(t.gx.size());
  for (size_t k = 0; k < t.gx.size(); ++k)
    e.hit_numerator[k] = -(t.gx[k] * pose.t.x() + t.gy[k] * pose.t.y() + t.gz[k] * pose.t.z() + t.gd[k]);
  if (hidden_from) {
    Other& o = e.other;
    o.on = true;
    const Eigen::Matrix3d Rt = hidden_from->R.transpose();
    for (int a = 0; a < 9; ++a) o.r[a] = Rt(a / 3, a % 3);
    for (int a = 0; a < 3; ++a) o.t[a] = hidden_from->t[a];
    o.fx = cam.fx, o.fy = cam.fy, o.cx = cam.cx, o.cy = cam.cy, o.umax = cam.width - 0.5, o.vmax = cam.height - 0.5;
  }
  e.pixel_key = Key32(scene_.seed, kPixelSamples + eye);
  e.sun_key = Key32(scene_.seed, kSunSamples + eye);
  e.sun = scene_.has_sun && scene_.sun.irradiance > 0;
  Eigen::Vector3d L = scene_.sun.Direction(), La, Lb;
  Basis(L, La, Lb);
  const double disc = std::tan(Deg2Rad(scene_.sun.angular_diameter) / 2);
  for (int a = 0; a < 3; ++a)
    e.sun_points.L[a] = float(L[a]), e.sun_points.a[a] = float(disc * La[a]), e.sun_points.b[a] = float(disc * Lb[a]);
  for (int c = 0; c < 3; ++c) {
    e.sun_rgb[c] = float(scene_.sun.color[c] * scene_.sun.irradiance / kPi);
    e.amb_rgb[c] = float(scene_.ambient.color[c] * scene_.ambient.radiance);
  }

  EyeImages out;
  out.radiance.create(cam.height, cam.width, CV_32FC3);
  out.depth.create(cam.height, cam.width, CV_32FC1);
  out.mask.create(cam.height, cam.width, CV_16UC1);
  if (hidden_from) out.occlusion.create(cam.height, cam.width, CV_8UC1);
  const int ts = std::max(1, scene_.render.tile);
  const int tiles_x = (cam.width + ts - 1) / ts, tiles_y = (cam.height + ts - 1) / ts;
  std::atomic<long> shadow{0}, occlusion{0};
  tbb::parallel_for(tbb::blocked_range<int>(0, tiles_x * tiles_y, 1), [&](const tbb::blocked_range<int>& r) {
    for (int i = r.begin(); i != r.end(); ++i) {
      const int x0 = (i % tiles_x) * ts, y0 = (i / tiles_x) * ts;
      long s = 0, o = 0;
      RenderTile(e, x0, y0, std::min(cam.width, x0 + ts) - x0, std::min(cam.height, y0 + ts) - y0, out, &s, &o);
      shadow += s, occlusion += o;
      if (progress) progress->Add(1);
    }
  });
  // Ray counts (for benchmarks): pixel-centre rays + samples, shadow and occlusion rays cast.
  out.primary_rays = static_cast<long>(cam.width) * cam.height * (1 + grid_ * grid_);
  out.shadow_rays = shadow.load();
  out.occlusion_rays = occlusion.load();
  return out;
}

void Renderer::RenderTile(const Eye& e, int x0, int y0, int w, int h, EyeImages& out, long* shadow_count,
                          long* occlusion_count) const {
  const CameraSpec& cam = scene_.camera;
  const Triangles& tri = *tri_;
  const int n = w * h, spp = grid_ * grid_, ns = n * spp, ks = penumbra_rays_;
  const float ox = float(e.pose.t.x()), oy = float(e.pose.t.y()), oz = float(e.pose.t.z());
  const double origin[3] = {e.pose.t.x(), e.pose.t.y(), e.pose.t.z()};
  thread_local Scratch sc;

  // 1. Ground truth: the ray through each pixel's centre, the distance recomputed in
  //    double against the plane of the triangle Embree hit; the occlusion mask's rays.
  float *cx = Grow(sc.cx, n), *cy = Grow(sc.cy, n);
  uint32_t *pixel_key = Grow(sc.pixel_key, n), *sun_key = Grow(sc.sun_key, n);
  for (int yy = 0; yy < h; ++yy)
    for (int xx = 0; xx < w; ++xx) {
      const int i = yy * w + xx, x = x0 + xx, y = y0 + yy;
      cx[i] = float(x), cy[i] = float(y);
      const uint32_t pixel = static_cast<uint32_t>(y) * static_cast<uint32_t>(cam.width) + static_cast<uint32_t>(x);
      pixel_key[i] = Hash32(e.pixel_key, pixel), sun_key[i] = Hash32(e.sun_key, pixel);
    }
  RayStream& c = sc.centre;
  c.Resize(n);
  PixelRays(e.dir, ox, oy, oz, n, cx, cy, c.org_x.data(), c.org_y.data(), c.org_z.data(), c.dir_x.data(),
            c.dir_y.data(), c.dir_z.data(), c.tfar.data());
  embree_.Intersect(c, true);
  GroundTruth(n, cx, cy, c.geom_id.data(), c.prim_id.data(), tri.first.data(), e.hit_numerator.data(), tri.gx.data(),
              tri.gy.data(), tri.gz.data(), e.da, e.db, e.dc, origin, e.other, Grow(sc.depth, n), Grow(sc.id, n),
              Grow(sc.outside, n), Grow(sc.seg_x, n), Grow(sc.seg_y, n), Grow(sc.seg_z, n));
  long n_occ = 0;
  if (e.other.on) {
    RayStream& occ = sc.occlusion;
    occ.Resize(n);
    n_occ = OcclusionRays(n, float(e.other.t[0]), float(e.other.t[1]), float(e.other.t[2]), c.geom_id.data(),
                          sc.outside.data(), sc.seg_x.data(), sc.seg_y.data(), sc.seg_z.data(), occ.org_x.data(),
                          occ.org_y.data(), occ.org_z.data(), occ.dir_x.data(), occ.dir_y.data(), occ.dir_z.data(),
                          occ.tfar.data());
    embree_.Occluded(occ, true);  // from one centre to neighbouring points: coherent
    Occluded(n, occ.tfar.data(), sc.outside.data());
  }
  *occlusion_count = n_occ;
  for (int yy = 0; yy < h; ++yy) {
    std::copy_n(&sc.depth[yy * w], w, out.depth.ptr<float>(y0 + yy) + x0);
    std::copy_n(&sc.id[yy * w], w, out.mask.ptr<uint16_t>(y0 + yy) + x0);
    if (e.other.on) std::copy_n(&sc.outside[yy * w], w, out.occlusion.ptr<uint8_t>(y0 + yy) + x0);
  }

  // 2. Antialiasing: the samples, sample-major (index s * n + pixel, so that one stream
  //    packet holds neighbouring pixels), jittered in a grid x grid stratification.
  Jitter(n, grid_, cx, cy, pixel_key, Grow(sc.sx, ns), Grow(sc.sy, ns));
  RayStream& r = sc.samples;
  r.Resize(ns);
  PixelRays(e.dir, ox, oy, oz, ns, sc.sx.data(), sc.sy.data(), r.org_x.data(), r.org_y.data(), r.org_z.data(),
            r.dir_x.data(), r.dir_y.data(), r.dir_z.data(), r.tfar.data());
  embree_.Intersect(r, true);

  // 3. Surface points.
  for (auto* a : {&sc.px, &sc.py, &sc.pz, &sc.nx, &sc.ny, &sc.nz, &sc.fp, &sc.u, &sc.v, &sc.ar, &sc.ag, &sc.ab, &sc.lr,
                  &sc.lg, &sc.lb})
    Grow(*a, ns);
  Grow(sc.object, ns);
  const int sky = static_cast<int>(embree_.objects().size());
  SurfacePoints(ns, sky, ox, oy, oz, 1.0f / float(std::min(cam.fx, cam.fy)), r.geom_id.data(), r.tfar.data(),
                r.dir_x.data(), r.dir_y.data(), r.dir_z.data(), r.ng_x.data(), r.ng_y.data(), r.ng_z.data(),
                sc.px.data(), sc.py.data(), sc.pz.data(), sc.nx.data(), sc.ny.data(), sc.nz.data(), sc.fp.data(),
                sc.object.data());

  // 4. Albedo: the texture of each object the tile sees, evaluated at all its samples at
  //    once (a mixed tile evaluates both textures everywhere: simpler and cheaper than
  //    gathering), selected per sample. The sky's albedo is 1 (it sees L_amb c_amb).
  std::fill_n(sc.ar.data(), ns, 1.0f), std::fill_n(sc.ag.data(), ns, 1.0f), std::fill_n(sc.ab.data(), ns, 1.0f);
  sc.seen.assign(sky + 1, 0);
  for (int j = 0; j < ns; ++j) sc.seen[sc.object[j]] = 1;
  for (int o = 0; o < sky; ++o) {
    if (!sc.seen[o]) continue;
    const SurfaceObject& obj = embree_.objects()[o];
    ObjectFrame frame;
    for (int a = 0; a < 3; ++a) {
      frame.o[a] = float(obj.origin[a]);
      for (int b = 0; b < 3; ++b) frame.a[a][b] = float(obj.axes(b, a));
    }
    FaceCoordinates(ns, frame, sc.px.data(), sc.py.data(), sc.pz.data(), sc.nx.data(), sc.ny.data(), sc.nz.data(),
                    sc.u.data(), sc.v.data());
    float *tr = Grow(sc.tr, ns), *tg = Grow(sc.tg, ns), *tb = Grow(sc.tb, ns);
    EvaluateTextures(obj.material->texture, obj.texture_seed, ns, sc.u.data(), sc.v.data(), sc.fp.data(), tr, tg, tb);
    const cv::Vec3d& col = obj.material->color;
    ObjectAlbedo(ns, o, float(col[0]), float(col[1]), float(col[2]), sc.object.data(), tr, tg, tb, sc.ar.data(),
                 sc.ag.data(), sc.ab.data());
  }
  Ambient(ns, e.amb_rgb[0], e.amb_rgb[1], e.amb_rgb[2], sc.ar.data(), sc.ag.data(), sc.ab.data(), sc.lr.data(),
          sc.lg.data(), sc.lb.data());

  // 5. The sun. First one shadow ray per sample, towards its own stratum of the disc.
  //    Where that finds the edge of a shadow in the tile (samples that see the sun and
  //    samples blocked from it), the tile's sunlight is done again with `ks` rays per
  //    sample (render.shadow_rays), the first pass discarded; elsewhere more rays would
  //    only confirm the first (full light, umbra, or a hard sun).
  long n_shadow = 0;
  if (e.sun) {
    RayStream& sh = sc.shadows;
    sh.Resize(ns);
    for (auto* a : {&sc.lx, &sc.ly, &sc.lz, &sc.cosine}) Grow(*a, static_cast<size_t>(ns) * ks);
    // One stream per point of the samples (k), all samples in it (inactive where not
    // needed: Embree skips those): the arrays line up with the samples'.
    auto pass = [&](int points_per_sample, uint32_t salt) {
      for (int k = 0; k < points_per_sample; ++k) {
        const size_t at = static_cast<size_t>(k) * ns;
        for (int s = 0; s < spp; ++s)
          SunPoints(n, e.sun_points, s, k, points_per_sample, salt, sun_key, &sc.nx[s * n], &sc.ny[s * n],
                    &sc.nz[s * n], &sc.lx[at + s * n], &sc.ly[at + s * n], &sc.lz[at + s * n],
                    &sc.cosine[at + s * n]);
        n_shadow += ShadowRays(ns, sky, sc.object.data(), sc.px.data(), sc.py.data(), sc.pz.data(), sc.nx.data(),
                               sc.ny.data(), sc.nz.data(), &sc.lx[at], &sc.ly[at], &sc.lz[at], &sc.cosine[at],
                               sh.org_x.data(), sh.org_y.data(), sh.org_z.data(), sh.dir_x.data(), sh.dir_y.data(),
                               sh.dir_z.data(), sh.tfar.data());
        // Sun rays of one tile share (nearly) one direction and nearby origins: coherent.
        embree_.Occluded(sh, true);
        if (points_per_sample == 1 && ks > 1 && ShadowEdge(ns, sh.tfar.data())) return false;
        SunLight(ns, e.sun_rgb[0], e.sun_rgb[1], e.sun_rgb[2], 1.0f / float(points_per_sample), sh.tfar.data(),
                 &sc.cosine[at], sc.ar.data(), sc.ag.data(), sc.ab.data(), sc.lr.data(), sc.lg.data(), sc.lb.data());
      }
      return true;
    };
    if (!pass(1, 0u)) pass(ks, 0x6a09e667u);
  }
  *shadow_count = n_shadow;

  // 6. The pixel values: the mean of each pixel's samples (box filter), summed in sample
  //    order into sample 0's arrays, stored BGR row by row.
  for (int s = 1; s < spp; ++s) {
    Accumulate(n, &sc.lr[s * n], sc.lr.data());
    Accumulate(n, &sc.lg[s * n], sc.lg.data());
    Accumulate(n, &sc.lb[s * n], sc.lb.data());
  }
  thread_local std::vector<float> bgr;
  PixelMeans(n, spp, sc.lr.data(), sc.lg.data(), sc.lb.data(), Grow(bgr, 3 * static_cast<size_t>(n)));
  for (int yy = 0; yy < h; ++yy) std::copy_n(&bgr[3 * yy * w], 3 * w, out.radiance.ptr<float>(y0 + yy) + 3 * x0);
}

}  // namespace stepover::render
