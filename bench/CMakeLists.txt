
# Robust vs paper method on the ten rendered scenes (issue 4's closing note; not a test).
add_executable(robust_vs_paper robust_vs_paper.cc)
target_link_libraries(robust_vs_paper PRIVATE stepover_robust stepover_paper stepover_pipeline stepover_render stepover_core)
target_compile_definitions(robust_vs_paper PRIVATE STEPOVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# Render benchmark (issue 2): renderer vs Embree alone (streams and one ray at a time).
add_executable(render_bench render_bench.cc)
target_link_libraries(render_bench PRIVATE stepover_render stepover_core embree TBB::tbb benchmark::benchmark)
target_compile_definitions(render_bench PRIVATE STEPOVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# The paper's method: per-stage ms on one thread, SIFT in the mask vs full frame (issue 3).
add_executable(bench_pipeline bench_pipeline.cc)
target_link_libraries(bench_pipeline PRIVATE stepover_paper stepover_pipeline stepover_render stepover_core)
target_compile_definitions(bench_pipeline PRIVATE STEPOVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
