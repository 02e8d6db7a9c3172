#include "pipeline/robust/robust_pcl.h"

#include <mutex>

#include "core/module.h"

// Defined when robust_pcl_module.cc is linked into the program (weak: no definition
// leaves it null, and the table comes from the module).
extern "C" const void* stepover_robust_pcl_api() __attribute__((weak));

namespace stepover::pipeline {

const RobustPclApi& RobustPcl() {
  static const RobustPclApi* api = nullptr;
  static std::once_flag once;
  std::call_once(once, [] {
    const void* table = stepover_robust_pcl_api ? stepover_robust_pcl_api()
                                                : LoadModuleApi("stepover-pcl.so", "stepover_robust_pcl_api");
    api = static_cast<const RobustPclApi*>(table);
  });
  return *api;
}

}  // namespace stepover::pipeline
