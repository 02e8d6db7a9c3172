// Render benchmark (issue 2): paper_box at 640x480 and 1280x720, spp 1 and 4, in ms
// per stereo pair and rays per second, against Embree alone casting the same rays
// (pixel-centre, sample and shadow rays of both eyes plus the occlusion rays; no
// shading, textures or sensor) as streams, and one rtcIntersect1/rtcOccluded1 per ray.
// Prints the machine first; writes a Markdown table (results/bench_render.md).
//   render_bench [--threads N] [--md FILE] [benchmark flags]
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/threads.h"
#include "render/embree_scene.h"
#include "render/random.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "render/stereo_pair.h"

namespace stepover::render {
namespace {

Scene BenchScene(int width, int spp) {
  Scene s = LoadScene(std::string(STEPOVER_SOURCE_DIR) + "/scenes/paper_box.json");
  const double f = width / 640.0;
  const int height = width == 1280 ? 720 : 480;
  s.camera.fx *= f;
  s.camera.fy *= f;  // square pixels; 1280x720 crops the 4:3 field vertically
  s.camera.width = width;
  s.camera.height = height;
  s.camera.cx = (width - 1) / 2.0;
  s.camera.cy = (height - 1) / 2.0;
  s.render.spp = spp;
  return s;
}

void InitRay(RTCRay& r, const Eigen::Vector3d& o, const Eigen::Vector3d& d, float tfar) {
  r.org_x = float(o.x()), r.org_y = float(o.y()), r.org_z = float(o.z());
  r.dir_x = float(d.x()), r.dir_y = float(d.y()), r.dir_z = float(d.z());
  r.tnear = 0, r.tfar = tfar, r.time = 0, r.mask = ~0u, r.id = 0, r.flags = 0;
}
void InitRayHit(RTCRayHit& rh, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  InitRay(rh.ray, o, d, INFINITY);
  rh.hit.geomID = rh.hit.primID = rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

// Casts, per tile of one eye, the rays the renderer casts: pixel centres, the
// jittered samples, and `shadow_rays` sun rays per lit sample hit; then the
// occlusion rays (right optical centre to each left pixel-centre hit). `single`:
// one rtcIntersect1 / rtcOccluded1 per ray instead of streams. Returns the ray count.
long CastRaw(const Scene& s, const EmbreeScene& e, bool single, double* embree_ms) {
  std::atomic<long> ns{0};  // thread time inside the Embree calls only
  auto timed = [&](auto&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    ns += std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
  };
  const CameraSpec& cam = s.camera;
  const int t = s.render.tile, tx = (cam.width + t - 1) / t, ty = (cam.height + t - 1) / t;
  const int grid = static_cast<int>(std::ceil(std::sqrt(s.render.spp) - 1e-9)), spp = grid * grid;
  const Eigen::Vector3d L = s.sun.Direction();
  const double disc = std::tan(Deg2Rad(s.sun.angular_diameter) / 2);
  const int nshadow = disc > 0 ? s.render.shadow_rays : 1;
  std::atomic<long> rays{0};
  auto intersect = [&](std::vector<RTCRayHit>& r, bool coherent) {
    timed([&] {
      if (!single) return e.Intersect(r, coherent);
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      for (RTCRayHit& rh : r) rtcIntersect1(e.handle(), &ctx, &rh);
    });
  };
  auto occluded = [&](std::vector<RTCRay>& r, bool coherent) {
    timed([&] {
      if (!single) return e.Occluded(r, coherent);
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      for (RTCRay& ray : r) rtcOccluded1(e.handle(), &ctx, &ray);
    });
  };
  const Pose right = cam.RightPose();
  for (int eye = 0; eye < 2; ++eye) {
    const Pose pose = eye == 0 ? cam.LeftPose() : right;
    tbb::parallel_for(tbb::blocked_range<int>(0, tx * ty, 1), [&](const tbb::blocked_range<int>& r) {
      std::vector<RTCRayHit> prim, centre;
      std::vector<RTCRay> shadow, occ;
      for (int i = r.begin(); i != r.end(); ++i) {
        const int x0 = (i % tx) * t, y0 = (i / tx) * t, x1 = std::min(cam.width, x0 + t), y1 = std::min(cam.height, y0 + t);
        centre.clear(), prim.clear(), shadow.clear(), occ.clear();
        for (int y = y0; y < y1; ++y)
          for (int x = x0; x < x1; ++x) {
            centre.emplace_back();
            InitRayHit(centre.back(), pose.t, pose.R * PixelDirection(cam, x, y));
            RandomStream rng(s.seed, 0x5a3d1e + eye, x, y);
            for (int k = 0; k < spp; ++k) {
              prim.emplace_back();
              InitRayHit(prim.back(), pose.t,
                         pose.R * PixelDirection(cam, x - 0.5 + ((k % grid) + rng.Uniform()) / grid,
                                                 y - 0.5 + ((k / grid) + rng.Uniform()) / grid));
            }
          }
        intersect(centre, true);
        intersect(prim, true);
        RandomStream rng(s.seed, 0x5a3d1e + 16 + eye, x0, y0);
        for (const RTCRayHit& h : prim) {
          if (h.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
          Eigen::Vector3d n(h.hit.Ng_x, h.hit.Ng_y, h.hit.Ng_z);
          const Eigen::Vector3d d(h.ray.dir_x, h.ray.dir_y, h.ray.dir_z);
          n.normalize();
          if (n.dot(d) > 0) n = -n;
          if (n.dot(L) <= 0) continue;
          const Eigen::Vector3d o = Eigen::Vector3d(h.ray.org_x, h.ray.org_y, h.ray.org_z) + h.ray.tfar * d + 1e-5 * n;
          for (int k = 0; k < nshadow; ++k) {
            double a, b;
            do {
              a = 2 * rng.Uniform() - 1, b = 2 * rng.Uniform() - 1;
            } while (a * a + b * b > 1);
            shadow.emplace_back();
            InitRay(shadow.back(), o, (L + disc * a * L.unitOrthogonal() + disc * b * L.cross(L.unitOrthogonal())).normalized(), INFINITY);
          }
        }
        occluded(shadow, true);  // as the renderer: one direction, nearby origins
        if (eye == 0)
          for (const RTCRayHit& h : centre) {
            if (h.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
            const Eigen::Vector3d d(h.ray.dir_x, h.ray.dir_y, h.ray.dir_z);
            const Eigen::Vector3d P = Eigen::Vector3d(h.ray.org_x, h.ray.org_y, h.ray.org_z) + h.ray.tfar * d;
            occ.emplace_back();
            InitRay(occ.back(), right.t, P - right.t, 1.0f - 1e-5f);
          }
        occluded(occ, true);
        rays += static_cast<long>(centre.size() + prim.size() + shadow.size() + occ.size());
      }
    });
  }
  *embree_ms = ns.load() / 1e6;
  return rays.load();
}

void BM_Render(benchmark::State& state, int width, int spp) {
  const Scene s = BenchScene(width, spp);
  long rays = 0;
  for (auto _ : state) {
    const StereoPair p = RenderStereoPair(s, {false});
    rays = p.truth["render"]["primary_rays"].get<long>() + p.truth["render"]["shadow_rays"].get<long>();
    benchmark::DoNotOptimize(p.left.data);
  }
  state.counters["rays"] = static_cast<double>(rays);
  state.counters["rays_per_s"] = benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Raw(benchmark::State& state, int width, int spp, bool single) {
  const Scene s = BenchScene(width, spp);
  const EmbreeScene e(s);
  long rays = 0;
  double embree_ms = 0;
  for (auto _ : state) rays = CastRaw(s, e, single, &embree_ms);
  state.counters["rays"] = static_cast<double>(rays);
  state.counters["embree_ms"] = embree_ms;  // summed over threads, last iteration
  state.counters["rays_per_s"] = benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kIsIterationInvariantRate);
}

// Collects the runs for the Markdown table while printing as usual.
class TableReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& r : runs) {
      if (r.run_type != Run::RT_Iteration) continue;
      std::string name = r.benchmark_name();
      for (const char* suffix : {"/process_time", "/real_time"}) {
        const auto at = name.find(suffix);
        if (at != std::string::npos) name.erase(at);
      }
      Row& row = rows[name];
      row.ms = r.real_accumulated_time / static_cast<double>(r.iterations) * 1e3;  // seconds in total
      row.cpu_ms = r.cpu_accumulated_time / static_cast<double>(r.iterations) * 1e3;
      auto it = r.counters.find("rays");
      if (it != r.counters.end()) row.rays = it->second.value;
      it = r.counters.find("embree_ms");
      if (it != r.counters.end()) row.embree_ms = it->second.value;
    }
  }
  struct Row {
    double ms = 0, cpu_ms = 0, rays = 0, embree_ms = 0;
  };
  std::map<std::string, Row> rows;
};

}  // namespace
}  // namespace stepover::render

int main(int argc, char** argv) {
  using namespace stepover;
  using namespace stepover::render;
  int threads = 0;
  std::string md = std::string(STEPOVER_SOURCE_DIR) + "/results/bench_render.md";
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) {
      threads = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--md") && i + 1 < argc) {
      md = argv[++i];
    } else {
      args.push_back(argv[i]);
    }
  }
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  ThreadLimit limit(threads);
  const Environment env = CurrentEnvironment(limit.threads());
  std::printf("%s\n", ToMarkdown(env).c_str());
  struct Config {
    int width, spp;
  };
  const Config configs[] = {{640, 1}, {640, 4}, {1280, 1}, {1280, 4}};
  for (const Config& c : configs) {
    const std::string tag = std::to_string(c.width) + "x" + (c.width == 1280 ? "720" : "480") + "/spp" + std::to_string(c.spp);
    benchmark::RegisterBenchmark(("render/" + tag).c_str(), BM_Render, c.width, c.spp)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
    benchmark::RegisterBenchmark(("embree_streams/" + tag).c_str(), BM_Raw, c.width, c.spp, false)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
    benchmark::RegisterBenchmark(("embree_1/" + tag).c_str(), BM_Raw, c.width, c.spp, true)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
  }
  TableReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();

  std::ostringstream o;
  // A shared machine inflates wall-clock figures: record how busy it was.
  std::string load = "unknown";
  try {
    load = ReadFile("/proc/loadavg");
    load = load.substr(0, load.find(' ', load.find(' ', load.find(' ') + 1) + 1));
  } catch (...) {
  }
  o << "# Render benchmark: paper_box, one stereo pair\n\n" << ToMarkdown(env) << "Load average (1, 5, 15 min) at the end of the run: " << load << ".\n\n"
    << "`render`: RenderStereoPair (both eyes: pixel-centre ground-truth rays, jittered samples, soft-shadow rays, "
       "shading and textures, sensor, occlusion mask; no file writing). `embree streams`: Embree alone casting the "
       "same rays as rtcIntersect1M/rtcOccluded1M streams per tile (no shading). `embree 1`: the same rays, one "
       "rtcIntersect1/rtcOccluded1 each. Wall-clock ms per stereo pair (and the process CPU ms, which is the "
       "fairer figure on a shared machine), "
    << limit.threads() << " thread(s). `in Embree`: thread-ms spent inside the Embree calls alone (ray set-up "
       "excluded). Ratios: render CPU ms over streams CPU ms (ray set-up included) and over in-Embree ms; "
       "1-by-1 over streams, in Embree.\n\n"
    << "| image | spp | rays | render ms (cpu) | Mrays/s | streams ms (cpu) [in Embree] | 1-by-1 ms (cpu) [in Embree] | render / streams | render / in-Embree | 1-by-1 / streams in Embree |\n"
    << "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Config& c : configs) {
    const std::string tag = std::to_string(c.width) + "x" + (c.width == 1280 ? "720" : "480") + "/spp" + std::to_string(c.spp);
    const auto& r = reporter.rows["render/" + tag];
    const auto& s = reporter.rows["embree_streams/" + tag];
    const auto& one = reporter.rows["embree_1/" + tag];
    char line[512];
    // Rays: those Embree alone casts (the renderer's pixel-centre, sample, shadow and occlusion rays).
    std::snprintf(line, sizeof line,
                  "| %s | %d | %.2fM | %.0f (%.0f) | %.1f | %.0f (%.0f) [%.0f] | %.0f (%.0f) [%.0f] | %.2f | %.2f | %.2f |\n",
                  tag.substr(0, tag.find('/')).c_str(), c.spp, s.rays / 1e6, r.ms, r.cpu_ms,
                  r.ms > 0 ? s.rays / r.ms / 1e3 : 0.0, s.ms, s.cpu_ms, s.embree_ms, one.ms, one.cpu_ms, one.embree_ms,
                  s.cpu_ms > 0 ? r.cpu_ms / s.cpu_ms : 0.0, s.embree_ms > 0 ? r.cpu_ms / s.embree_ms : 0.0,
                  s.embree_ms > 0 ? one.embree_ms / s.embree_ms : 0.0);
    o << line;
  }
  MakeDirs(md.substr(0, md.rfind('/')));
  WriteFileAtomic(md, o.str());
  std::printf("wrote %s\n", md.c_str());
  return 0;
}
