#include "pipeline/robust/robust_pcl.h"

#include "core/module.h"

// Defined when robust_pcl_module.cc is linked into the program (weak: no definition
// leaves it null, and the table comes from the module).
extern "C" const void* stepover_robust_pcl_api() __attribute__((weak));

namespace stepover::pipeline {

const RobustPclApi& RobustPcl() {
  static const RobustPclApi& api =
      stepover_robust_pcl_api ? *static_cast<const RobustPclApi*>(stepover_robust_pcl_api())
                              : ModuleApi<RobustPclApi>("stepover-pcl.so", "stepover_robust_pcl_api");
  return api;
}

}  // namespace stepover::pipeline
