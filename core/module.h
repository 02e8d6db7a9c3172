#pragma once
// Lazily loaded modules: the parts of stepover whose libraries are heavy to load (PCL and
// its VTK and Boost; OpenCV's imgcodecs with GDAL and GDCM, ximgproc, stereo) are shared
// modules of their own, opened with dlopen the first time a run needs them, so that the
// program starts in milliseconds (ld.so spent 0.2 s resolving ~170 libraries before).
// A module exports one function per interface, `extern "C" const Api* name()`, returning
// a table of function pointers (a plain struct in a header both sides include).
#include <string>

namespace stepover {

// The table that module `file` (e.g. "stepover-pcl.so") returns from its function
// `symbol`, the module loaded once and kept. The module is looked for in
// $STEPOVER_MODULE_DIR alone when that is set; else beside the executable (a build
// tree's app/ folder holds the program and its modules), in <prefix>/lib/stepover for
// an installed <prefix>/bin/stepover, and in the app/ folder of the CMake build tree that
// holds the executable (the test and benchmark programs). Nothing is compiled in. Throws
// std::runtime_error naming every path tried (and dlopen's reason) when none loads.
const void* LoadModuleApi(const std::string& file, const char* symbol);

// LoadModuleApi's table as the interface it is (each module's header declares its Api).
template <class Api>
const Api& ModuleApi(const std::string& file, const char* symbol) {
  return *static_cast<const Api*>(LoadModuleApi(file, symbol));
}

}  // namespace stepover
