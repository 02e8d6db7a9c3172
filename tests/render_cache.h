#pragma once
// Renders a test scene, or reads the same render back from a cache shared by the test
// binaries of one source tree: $STEPOVER_TEST_RENDER_CACHE (unset: always render).
//
// The renderer is deterministic (the same scene gives the same bytes on any thread
// count), so a pair rendered by one build (release) is byte for byte what another
// build of the same sources (ASan + UBSan) would render. .ci/run points both test
// passes at one fresh folder: the sanitizer pass then checks the pipeline on the very
// pairs the release pass rendered, instead of re-rendering them under instrumentation
// (the renderer itself is checked under the sanitizers by tests/render/). The key is
// the scene as rendered (SceneToJson), so any change to a scene misses the cache; a
// change to the renderer's code is not seen: use the cache only within one tree state.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "render/scene.h"
#include "render/stereo_pair.h"

namespace stepover::testing {

namespace render_cache_detail {

inline uint64_t Fnv1a(const std::string& s) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ULL;
  return h;
}

inline void PutMat(std::ostream& o, const cv::Mat& m) {
  const int32_t hdr[3] = {m.rows, m.cols, m.empty() ? -1 : m.type()};
  o.write(reinterpret_cast<const char*>(hdr), sizeof hdr);
  if (m.empty()) return;
  const cv::Mat c = m.isContinuous() ? m : m.clone();
  o.write(reinterpret_cast<const char*>(c.data), static_cast<std::streamsize>(c.total() * c.elemSize()));
}

inline bool GetMat(std::istream& in, cv::Mat& m) {
  int32_t hdr[3];
  if (!in.read(reinterpret_cast<char*>(hdr), sizeof hdr)) return false;
  if (hdr[2] < 0) {
    m.release();
    return true;
  }
  m.create(hdr[0], hdr[1], hdr[2]);
  return static_cast<bool>(in.read(reinterpret_cast<char*>(m.data), static_cast<std::streamsize>(m.total() * m.elemSize())));
}

template <typename T>
void Put(std::ostream& o, const T& v) {
  o.write(reinterpret_cast<const char*>(&v), sizeof v);
}
template <typename T>
bool Get(std::istream& in, T& v) {
  return static_cast<bool>(in.read(reinterpret_cast<char*>(&v), sizeof v));
}

inline void PutCalib(std::ostream& o, const StereoCalib& c) {
  Put(o, c.image_width), Put(o, c.image_height), Put(o, c.K1), Put(o, c.K2), Put(o, c.R), Put(o, c.T);
  Put(o, c.R1), Put(o, c.R2), Put(o, c.P1), Put(o, c.P2), Put(o, c.Q);
  PutMat(o, c.D1), PutMat(o, c.D2);
  const uint8_t flags = (c.camera_height ? 1 : 0) | (c.floor_plane ? 2 : 0);
  Put(o, flags);
  Put(o, c.camera_height.value_or(0.0));
  Put(o, c.floor_plane.value_or(cv::Vec4d()));
}

inline bool GetCalib(std::istream& in, StereoCalib& c) {
  bool ok = Get(in, c.image_width) && Get(in, c.image_height) && Get(in, c.K1) && Get(in, c.K2) && Get(in, c.R) &&
            Get(in, c.T) && Get(in, c.R1) && Get(in, c.R2) && Get(in, c.P1) && Get(in, c.P2) && Get(in, c.Q) &&
            GetMat(in, c.D1) && GetMat(in, c.D2);
  uint8_t flags = 0;
  double h = 0;
  cv::Vec4d fp;
  ok = ok && Get(in, flags) && Get(in, h) && Get(in, fp);
  c.camera_height.reset();
  c.floor_plane.reset();
  if (flags & 1) c.camera_height = h;
  if (flags & 2) c.floor_plane = fp;
  return ok;
}

inline bool Load(const std::string& path, render::StereoPair& p) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::string magic(8, '\0');
  if (!in.read(&magic[0], 8) || magic != "SOVRPC01") return false;
  bool ok = true;
  for (cv::Mat* m : {&p.left, &p.right, &p.radiance_left, &p.radiance_right, &p.depth_left, &p.depth_right, &p.disp0,
                     &p.disp1, &p.mask_left, &p.mask_right, &p.occlusion_left})
    ok = ok && GetMat(in, *m);
  ok = ok && GetCalib(in, p.calib) && GetCalib(in, p.calib_true);
  uint64_t n = 0;
  ok = ok && Get(in, n) && n < (1u << 30);
  if (!ok) return false;
  std::string truth(n, '\0');
  if (!in.read(&truth[0], static_cast<std::streamsize>(n))) return false;
  p.truth = nlohmann::json::parse(truth);
  return Get(in, p.render_ms);
}

inline void Store(const std::string& path, const render::StereoPair& p) {
  // Temp file + rename: a concurrent reader (another test binary) never sees half a file.
  const std::string tmp = path + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream o(tmp, std::ios::binary);
    o.write("SOVRPC01", 8);
    for (const cv::Mat* m : {&p.left, &p.right, &p.radiance_left, &p.radiance_right, &p.depth_left, &p.depth_right,
                             &p.disp0, &p.disp1, &p.mask_left, &p.mask_right, &p.occlusion_left})
      PutMat(o, *m);
    PutCalib(o, p.calib);
    PutCalib(o, p.calib_true);
    const std::string truth = p.truth.dump();
    Put(o, static_cast<uint64_t>(truth.size()));
    o.write(truth.data(), static_cast<std::streamsize>(truth.size()));
    Put(o, p.render_ms);
    if (!o) {
      std::remove(tmp.c_str());
      return;  // a cache that cannot be written is no cache: the test still has its pair
    }
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace render_cache_detail

// The render of `scene` (no progress output), from the cache when it has it.
inline render::StereoPair RenderForTest(const render::Scene& scene) {
  namespace d = render_cache_detail;
  const char* dir = std::getenv("STEPOVER_TEST_RENDER_CACHE");
  std::string path;
  if (dir && *dir) {
    const std::string key = render::SceneToJson(scene).dump();
    char name[40];
    std::snprintf(name, sizeof name, "%016llx.pair", static_cast<unsigned long long>(d::Fnv1a(key)));
    path = (std::filesystem::path(dir) / name).string();
    render::StereoPair cached;
    if (d::Load(path, cached)) return cached;
  }
  render::RenderOptions ro;
  ro.progress = false;
  render::StereoPair pair = render::RenderStereoPair(scene, ro);
  if (!path.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(path).parent_path(), ec);
    d::Store(path, pair);
  }
  return pair;
}

}  // namespace stepover::testing
