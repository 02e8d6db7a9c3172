// Render benchmark (issues 2 and 10): paper_box at 640x480 and 1280x720, spp 1 and 4,
// in ms per stereo pair, against Embree alone casting the very same rays: one render's
// SOA streams (pixel-centre, sample, shadow and occlusion rays of both eyes, inactive
// lanes and all) are recorded once (EmbreeScene::Record), then replayed with
// rtcIntersectNp / rtcOccludedNp and nothing else: no ray set-up, shading, textures,
// ground truth or sensor. Prints the machine first; writes a Markdown table.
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
#include "render/renderer.h"
#include "render/scene.h"
#include "render/sensor.h"
#include "render/simd.h"
#include "render/stereo_pair.h"

namespace stepover::render {
namespace {

// paper_box at width x height, the field of view of its 640 px width kept (square
// pixels: 16:9 crops the 4:3 field vertically).
Scene BenchScene(int width, int height, int spp) {
  Scene s = LoadScene(std::string(STEPOVER_SOURCE_DIR) + "/scenes/paper_box.json");
  const double f = width / 640.0;
  s.camera.fx *= f;
  s.camera.fy *= f;
  s.camera.width = width;
  s.camera.height = height;
  s.camera.cx = (width - 1) / 2.0;
  s.camera.cy = (height - 1) / 2.0;
  s.render.spp = spp;
  return s;
}

// The streams one render of `s` casts (both eyes and the occlusion mask, as
// RenderStereoPair does; the sensor casts none).
std::vector<EmbreeScene::RecordedStream> RecordRays(const Scene& s, EmbreeScene& e) {
  std::vector<EmbreeScene::RecordedStream> log;
  e.Record(&log);
  const Renderer renderer(s, e);
  const Pose left = s.camera.LeftPose(), right = s.camera.RightPose();
  renderer.RenderEye(left, 0, &right, nullptr);
  renderer.RenderEye(right, 1, nullptr, nullptr);
  e.Record(nullptr);
  return log;
}

// Active rays (tnear 0 <= tfar) of the streams.
long ActiveRays(const std::vector<EmbreeScene::RecordedStream>& log) {
  long n = 0;
  for (const auto& r : log)
    for (size_t i = 0; i < r.rays.size(); ++i) n += r.rays.tfar[i] >= 0;
  return n;
}

// Embree alone: the recorded streams cast again, in parallel (one stream per task);
// returns the thread-ms spent inside the Embree calls.
double Replay(const EmbreeScene& e, const std::vector<EmbreeScene::RecordedStream>& log) {
  std::atomic<long> ns{0};
  tbb::parallel_for(tbb::blocked_range<size_t>(0, log.size(), 1), [&](const tbb::blocked_range<size_t>& range) {
    thread_local RayStream rays;
    for (size_t k = range.begin(); k != range.end(); ++k) {
      const RayStream& src = log[k].rays;
      rays.Resize(src.size());
      for (auto m : {&RayStream::org_x, &RayStream::org_y, &RayStream::org_z, &RayStream::dir_x, &RayStream::dir_y,
                     &RayStream::dir_z, &RayStream::tfar})
        std::copy_n((src.*m).begin(), src.size(), (rays.*m).begin());
      const auto t0 = std::chrono::steady_clock::now();
      if (log[k].intersect) e.Intersect(rays, true);
      else e.Occluded(rays, true);
      ns += std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
    }
  });
  return ns.load() / 1e6;
}

void BM_Render(benchmark::State& state, int width, int height, int spp) {
  const Scene s = BenchScene(width, height, spp);
  for (auto _ : state) {
    const StereoPair p = RenderStereoPair(s, {false});
    benchmark::DoNotOptimize(p.left.data);
  }
}

void BM_Embree(benchmark::State& state, int width, int height, int spp) {
  const Scene s = BenchScene(width, height, spp);
  EmbreeScene e(s);
  const auto log = RecordRays(s, e);
  double embree_ms = 0;
  for (auto _ : state) embree_ms = Replay(e, log);
  state.counters["rays"] = static_cast<double>(ActiveRays(log));
  state.counters["embree_ms"] = embree_ms;  // summed over threads, last iteration
}

void BM_Sensor(benchmark::State& state, int width, int height) {
  const Scene s = BenchScene(width, height, 1);
  cv::Mat radiance(height, width, CV_32FC3);
  cv::randu(radiance, 0.0, 0.8);
  for (auto _ : state) {
    const cv::Mat l = ApplySensor(radiance, s.sensor, s.seed, 0), r = ApplySensor(radiance, s.sensor, s.seed, 1);
    benchmark::DoNotOptimize(l.data);
    benchmark::DoNotOptimize(r.data);
  }
}

// Collects the runs for the Markdown table while printing as usual.
class TableReporter : public benchmark::ConsoleReporter {
 public:
  struct Row {
    double ms = 0, cpu_ms = 0, rays = 0, embree_ms = 0;
  };
  std::map<std::string, Row> rows;
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& r : runs) {
      if (r.run_type != Run::RT_Iteration) continue;
      std::string name = r.benchmark_name();
      for (const char* suffix : {"/min_time", "/process_time", "/real_time"}) {
        const auto at = name.find(suffix);
        if (at != std::string::npos) name.erase(at);
      }
      Row& row = rows[name];
      row.ms = r.real_accumulated_time / static_cast<double>(r.iterations) * 1e3;  // seconds in total
      row.cpu_ms = r.cpu_accumulated_time / static_cast<double>(r.iterations) * 1e3;
      if (auto it = r.counters.find("rays"); it != r.counters.end()) row.rays = it->second.value;
      if (auto it = r.counters.find("embree_ms"); it != r.counters.end()) row.embree_ms = it->second.value;
    }
  }
};

struct Config {
  int width, height, spp;
  std::string Tag() const { return std::to_string(width) + "x" + std::to_string(height) + "/spp" + std::to_string(spp); }
};

}  // namespace
}  // namespace stepover::render

int main(int argc, char** argv) {
  stepover::ConfigureProcessAllocator();  // as the stepover program does
  using namespace stepover;
  using namespace stepover::render;
  int threads = 0;
  std::string md;
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) threads = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--md") && i + 1 < argc) md = argv[++i];
    else args.push_back(argv[i]);
  }
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  ThreadLimit limit(threads);
  const Environment env = CurrentEnvironment(limit.threads());
  std::printf("%sVectorised loops: %s.\n\n", ToMarkdown(env).c_str(), simd::VectorIsa());
  const Config configs[] = {{640, 480, 1}, {640, 480, 4}, {1280, 720, 1}, {1280, 720, 4}, {1920, 1080, 4}};
  for (const Config& c : configs) {
    benchmark::RegisterBenchmark(("render/" + c.Tag()).c_str(), BM_Render, c.width, c.height, c.spp)
        ->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime()->MinTime(2.0);
    benchmark::RegisterBenchmark(("embree/" + c.Tag()).c_str(), BM_Embree, c.width, c.height, c.spp)
        ->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime()->MinTime(2.0);
  }
  for (const Config& c : {configs[0], configs[2]})
    benchmark::RegisterBenchmark(("sensor/" + c.Tag()).c_str(), BM_Sensor, c.width, c.height)
        ->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime()->MinTime(1.0);
  TableReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();

  std::ostringstream o;
  o << "Renderer vs Embree alone, " << limit.threads() << " thread(s). `render`: RenderStereoPair, both eyes: "
    << "pixel-centre ground-truth rays, jittered samples, soft-shadow rays, shading and textures, the occlusion "
       "mask, the sensor (no file writing). `Embree alone`: the same render's recorded SOA streams replayed "
       "(rtcIntersectNp / rtcOccludedNp, coherent; copying the rays in is all the set-up). ms per stereo pair, "
       "wall and (process CPU, the fairer figure on a shared machine); `in Embree`: thread-ms inside the Embree "
       "calls. Ratios of CPU ms. `sensor`: ApplySensor of both eyes (within `render`).\n\n"
    << "| image | spp | rays | render ms (cpu) | render cpu ms / Mpx | Embree alone ms (cpu) [in Embree] | render / Embree alone | render / in Embree | sensor ms (cpu) |\n"
    << "|---|---|---|---|---|---|---|---|---|\n";
  for (const Config& c : configs) {
    const auto& r = reporter.rows["render/" + c.Tag()];
    const auto& e = reporter.rows["embree/" + c.Tag()];
    const auto& s = reporter.rows["sensor/" + Config{c.width, c.height, 1}.Tag()];
    char line[512];
    std::snprintf(line, sizeof line, "| %dx%d | %d | %.2fM | %.0f (%.0f) | %.0f | %.0f (%.0f) [%.0f] | %.2f | %.2f | %s |\n",
                  c.width, c.height, c.spp, e.rays / 1e6, r.ms, r.cpu_ms, r.cpu_ms / (c.width * c.height / 1e6), e.ms,
                  e.cpu_ms, e.embree_ms,
                  e.cpu_ms > 0 ? r.cpu_ms / e.cpu_ms : 0.0, e.embree_ms > 0 ? r.cpu_ms / e.embree_ms : 0.0,
                  c.spp == 1 ? (std::to_string(static_cast<int>(std::lround(s.ms))) + " (" +
                                std::to_string(static_cast<int>(std::lround(s.cpu_ms))) + ")").c_str()
                             : "");
    o << line;
  }
  std::printf("\n%s", o.str().c_str());
  if (!md.empty()) {
    WriteFileAtomic(md, ToMarkdown(env) + "Vectorised loops: " + simd::VectorIsa() + ".\n\n" + o.str());
    std::printf("wrote %s\n", md.c_str());
  }
  return 0;
}
