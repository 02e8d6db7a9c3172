stepover_add_library(stepover_eval
  SOURCES disparity_metrics.cc sha256.cc sweep.cc dataset.cc metrics.cc evaluate.cc report.cc plots.cc check.cc real_stereo.cc real_data.cc
    eval_benchmark.cc
  DEPS stepover_robust stepover_paper stepover_stereo stepover_pipeline stepover_render stepover_core)
# The evaluation suite (issue 5): the default sweep is found relative to the source tree.
set_source_files_properties(evaluate.cc PROPERTIES COMPILE_DEFINITIONS "STEPOVER_SOURCE_ROOT=\"${CMAKE_SOURCE_DIR}\"")

# Real data (issue 6).
stepover_add_test(eval/disparity_metrics SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/disparity_metrics_test.cc
  DEPS stepover_eval TIMEOUT 120)
stepover_add_test(eval/real_matchers SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/real_matchers_test.cc
  DEPS stepover_eval TIMEOUT 120)

# Evaluation suite (issue 5).
stepover_add_test(eval/sweep SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/sweep_test.cc DEPS stepover_eval TIMEOUT 60)
stepover_add_test(eval/dataset SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/dataset_test.cc DEPS stepover_eval TIMEOUT 120)
stepover_add_test(eval/check SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/check_test.cc DEPS stepover_eval TIMEOUT 60)
stepover_add_test(eval/ci_check SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/ci_check_test.cc DEPS stepover_core TIMEOUT 120)
stepover_add_test(eval/metrics SOURCES ${CMAKE_SOURCE_DIR}/tests/eval/metrics_test.cc DEPS stepover_eval TIMEOUT 60)
