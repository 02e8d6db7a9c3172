stepover_add_library(stepover_eval
  SOURCES eval_placeholder.cc
  DEPS stepover_pipeline stepover_render stepover_core)
