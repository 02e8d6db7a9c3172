#include "core/module.h"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <stdexcept>
#include <vector>

namespace stepover {
namespace fs = std::filesystem;
namespace {

// The folders a module is looked for in, in order (core/module.h).
std::vector<fs::path> ModuleDirs() {
  if (const char* env = std::getenv("STEPOVER_MODULE_DIR"); env && *env) return {fs::path(env)};
  std::vector<fs::path> dirs;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return dirs;
  const fs::path bin = exe.parent_path();
  dirs.push_back(bin);
  dirs.push_back(bin.parent_path() / "lib/stepover");
  // A program elsewhere in a build tree (a test, a benchmark): the tree's root is the
  // nearest folder above it with a CMakeCache.txt, and the modules sit in its app/.
  for (fs::path d = bin; !d.empty(); d = d.parent_path()) {
    if (fs::is_regular_file(d / "CMakeCache.txt", ec)) {
      if (d / "app" != bin) dirs.push_back(d / "app");
      break;
    }
    if (d == d.root_path()) break;
  }
  return dirs;
}

}  // namespace

const void* LoadModuleApi(const std::string& file, const char* symbol) {
  // Each (module, symbol) is resolved once; the modules stay loaded for the process's life.
  static std::mutex mutex;
  static std::map<std::string, const void*> tables;
  std::lock_guard<std::mutex> lock(mutex);
  const std::string key = file + ":" + symbol;
  if (auto it = tables.find(key); it != tables.end()) return it->second;
  std::string tried;
  for (const fs::path& dir : ModuleDirs()) {
    const fs::path path = dir / file;
    std::error_code ec;
    if (!fs::exists(path, ec)) {
      tried += (tried.empty() ? "" : ", ") + path.string();
      continue;
    }
    // RTLD_LOCAL: the module's libraries (PCL, VTK, GDAL, ...) stay out of the global
    // scope, so that they cannot interpose on the program's symbols.
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* why = dlerror();
      throw std::runtime_error("cannot load the stepover module " + path.string() + ": " +
                               (why ? why : "dlopen failed"));
    }
    using Entry = const void* (*)();
    auto entry = reinterpret_cast<Entry>(dlsym(handle, symbol));
    if (!entry) throw std::runtime_error("the stepover module " + path.string() + " has no function " + symbol);
    const void* table = entry();
    tables[key] = table;
    return table;
  }
  throw std::runtime_error("the stepover module " + file + " was not found (looked for " + tried +
                           "; STEPOVER_MODULE_DIR names its folder). Reinstall stepover, or rebuild it.");
}

}  // namespace stepover
