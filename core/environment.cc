#include "core/environment.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <Eigen/Core>
#include <OpenEXR/OpenEXRConfig.h>
#include <embree3/rtcore_config.h>
#include <nlohmann/json.hpp>
#include <opencv2/core/version.hpp>
#include <oneapi/tbb/version.h>
#include <sys/utsname.h>

#include "core/error.h"

#include "stepover_revision.h"  // generated at build time (cmake/StepoverRevision.cmake)

#ifndef STEPOVER_CERES_VERSION
#define STEPOVER_CERES_VERSION "unknown"
#endif
#ifndef STEPOVER_PCL_VERSION
#define STEPOVER_PCL_VERSION "unknown"
#endif

namespace stepover {
namespace {
std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      auto c = line.find(':');
      if (c != std::string::npos) return line.substr(c + 2);
    }
  }
  return "unknown";
}
}  // namespace

Environment CurrentEnvironment(int threads_used) {
  Environment e;
  e.git_revision = STEPOVER_GIT_REVISION;
  e.cpu = CpuModel();
  e.hardware_threads = static_cast<int>(std::thread::hardware_concurrency());
  e.threads_used = threads_used;
  struct utsname u;
  if (::uname(&u) == 0) e.os = std::string(u.sysname) + " " + u.release + " " + u.machine;
#if defined(__clang__)
  e.compiler = "clang " __clang_version__;
#elif defined(__GNUC__)
  e.compiler = "gcc " __VERSION__;
#endif
  e.opencv = CV_VERSION;
  e.embree = RTC_VERSION_STRING;
  e.eigen = std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
            std::to_string(EIGEN_MINOR_VERSION);
  e.openexr = OPENEXR_VERSION_STRING;
  e.ceres = STEPOVER_CERES_VERSION;
  e.pcl = STEPOVER_PCL_VERSION;
  e.tbb = TBB_VERSION_STRING;
  return e;
}

nlohmann::json ToJson(const Environment& e) {
  return {{"git_revision", e.git_revision}, {"cpu", e.cpu},
          {"hardware_threads", e.hardware_threads}, {"threads_used", e.threads_used},
          {"os", e.os}, {"compiler", e.compiler},
          {"libraries", {{"opencv", e.opencv}, {"embree", e.embree}, {"eigen", e.eigen}, {"openexr", e.openexr},
                         {"ceres", e.ceres}, {"pcl", e.pcl}, {"tbb", e.tbb}}}};
}

std::string ToMarkdown(const Environment& e) {
  std::ostringstream o;
  o << "Machine: " << e.cpu << ", " << e.hardware_threads << " hardware threads (" << e.threads_used
    << " used), " << e.os << ". Build: " << e.compiler << ", git " << e.git_revision << ".\n"
    << "Libraries: OpenCV " << e.opencv << ", Embree " << e.embree << ", Eigen " << e.eigen << ", OpenEXR "
    << e.openexr << ", Ceres " << e.ceres << ", PCL " << e.pcl << ", TBB " << e.tbb << ".\n";
  return o.str();
}

const char* BuildRevision() { return STEPOVER_GIT_REVISION; }

namespace {
namespace fs = std::filesystem;
bool IsDataDir(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p / "scenes/sweeps/default.json", ec);
}
// The source tree of the CMake build tree that holds `exe`: the nearest CMakeCache.txt
// above it names it (CMAKE_HOME_DIRECTORY). Read at run time; nothing is compiled in.
fs::path SourceTreeOfBuild(const fs::path& exe) {
  for (fs::path d = exe.parent_path(); !d.empty(); d = d.parent_path()) {
    std::ifstream cache(d / "CMakeCache.txt");
    if (cache) {
      const std::string key = "CMAKE_HOME_DIRECTORY:INTERNAL=";
      for (std::string line; std::getline(cache, line);)
        if (line.rfind(key, 0) == 0) return line.substr(key.size());
      return {};
    }
    if (d == d.root_path()) break;
  }
  return {};
}
}  // namespace

std::string DataDir() {
  if (const char* env = std::getenv("STEPOVER_DATA_DIR"); env && *env) {
    if (!IsDataDir(env))
      throw InputError(env, "STEPOVER_DATA_DIR", "a stepover data folder (holding scenes/sweeps/default.json)");
    return env;
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share/stepover";
    if (IsDataDir(installed)) return installed.string();
    const fs::path source = SourceTreeOfBuild(exe);
    if (!source.empty() && IsDataDir(source)) return source.string();
  }
  throw InputError(ec ? std::string("/proc/self/exe") : exe.string(), "data folder",
                   "an installed stepover (<prefix>/bin/stepover beside <prefix>/share/stepover/scenes) or a "
                   "binary in its CMake build tree; or set STEPOVER_DATA_DIR");
}

void ConfigureProcessAllocator() {
#if defined(__GLIBC__)
  // Images and ray buffers (megabytes each) are allocated and freed for every pair: keep
  // them on the heap (~10 % of the CPU of `stepover dataset` went to page faults, issue
  // 10). Setting the trim threshold switches glibc's adaptive mmap threshold off, so both
  // are set.
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
}

}  // namespace stepover
