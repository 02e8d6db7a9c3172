#pragma once
// Results carry their environment (STYLE.md 7): git revision, CPU, threads, libraries.
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace stepover {

struct Environment {
  std::string git_revision;  // "unknown" outside a git checkout
  std::string cpu;           // model name from /proc/cpuinfo
  int hardware_threads = 0;
  int threads_used = 0;
  std::string os;
  std::string compiler;
  std::string opencv, embree, eigen, openexr, ceres, pcl, tbb;
};

// `threads_used`: the worker count the run used.
Environment CurrentEnvironment(int threads_used);
nlohmann::json ToJson(const Environment& env);
// A short Markdown block ("Machine: ..., git ..., libraries ...") for reports.
std::string ToMarkdown(const Environment& env);

}  // namespace stepover
