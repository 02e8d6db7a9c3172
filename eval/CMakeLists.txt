stepover_add_library(stepover_eval
  SOURCES disparity_metrics.cc
  DEPS stepover_pipeline stepover_render stepover_core)
