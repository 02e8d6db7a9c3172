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

// The git revision the binary was built from (stamped at build time: `git describe`,
// "-dirty" when tracked sources outside results/ differed from HEAD; "unknown" outside git).
const char* BuildRevision();

// The allocator settings of every stepover process (the program and the benchmarks,
// called first in main): glibc keeps freed blocks up to 256 MB on the heap instead of
// returning each to the kernel (mmap/munmap per image buffer makes every page fault in
// again on the next pair). No effect under another C library or a sanitizer's allocator.
void ConfigureProcessAllocator();

// The folder holding the data the program ships (scenes/, scenes/sweeps/, eval/bounds/),
// found at run time from the executable's own path (/proc/self/exe): $STEPOVER_DATA_DIR if
// set; else <prefix>/share/stepover for an installed <prefix>/bin/stepover; else, for a
// binary in a CMake build tree, that tree's source folder (read from its CMakeCache.txt).
// Throws InputError when none holds scenes/sweeps/default.json.
std::string DataDir();

}  // namespace stepover
