#include "core/environment.h"

#include <cstdio>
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

#ifndef STEPOVER_GIT_REVISION
#define STEPOVER_GIT_REVISION "unknown"
#endif
#ifndef STEPOVER_CERES_VERSION
#define STEPOVER_CERES_VERSION "unknown"
#endif
#ifndef STEPOVER_PCL_VERSION
#define STEPOVER_PCL_VERSION "unknown"
#endif

namespace stepover {
namespace {
std::string RunGit() {
  FILE* p = ::popen("git -C \"" STEPOVER_SOURCE_ROOT "\" rev-parse --short=12 HEAD 2>/dev/null", "r");
  if (!p) return STEPOVER_GIT_REVISION;
  char buf[64] = {0};
  std::string out;
  if (std::fgets(buf, sizeof buf, p)) out = buf;
  ::pclose(p);
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  if (out.empty()) return STEPOVER_GIT_REVISION;
  // Dirty = the sources differ from HEAD; the committed reports under results/ (which a
  // run is rewriting while it asks) do not count.
  FILE* d = ::popen("git -C \"" STEPOVER_SOURCE_ROOT
                    "\" status --porcelain --untracked-files=no -- . \":(exclude)results\" 2>/dev/null",
                    "r");
  if (d) {
    if (std::fgets(buf, sizeof buf, d)) out += "-dirty";
    ::pclose(d);
  }
  return out;
}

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
  e.git_revision = RunGit();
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

}  // namespace stepover
