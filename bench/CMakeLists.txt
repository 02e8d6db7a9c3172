
# Robust vs paper method on the ten rendered scenes (issue 4's closing note; not a test).
add_executable(robust_vs_paper robust_vs_paper.cc)
# The PCL calls linked in (pipeline/robust/robust_pcl.h), not loaded: the timings hold no dlopen.
target_link_libraries(robust_vs_paper PRIVATE stepover_robust stepover_robust_pcl stepover_paper stepover_pipeline stepover_render
                      stepover_core opencv_imgcodecs)
target_compile_definitions(robust_vs_paper PRIVATE STEPOVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# Render benchmark (issue 2): renderer vs Embree alone (streams and one ray at a time).
add_executable(render_bench render_bench.cc)
target_link_libraries(render_bench PRIVATE stepover_render stepover_core embree TBB::tbb benchmark::benchmark)
target_compile_definitions(render_bench PRIVATE STEPOVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# The paper's method: per-stage ms on one thread, SIFT in the mask vs full frame (issue 3).
add_executable(bench_pipeline bench_pipeline.cc)
target_link_libraries(bench_pipeline PRIVATE stepover_paper stepover_pipeline stepover_render stepover_core)
target_compile_definitions(bench_pipeline PRIVATE STEPOVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# The robust method's dense matcher on a rendered dataset: coverage and EPE in the box and
# on the floor per SGBM variant and condition (issue 12.3; not a test).
add_executable(matcher_study matcher_study.cc)
target_link_libraries(matcher_study PRIVATE stepover_eval stepover_robust_pcl stepover_stereo stepover_pipeline stepover_core TBB::tbb)

# Soft-shadow noise (issue 10): per-pixel variance over seeds in the sun's penumbra.
add_executable(penumbra_noise penumbra_noise.cc)
target_link_libraries(penumbra_noise PRIVATE stepover_render stepover_core)
target_compile_definitions(penumbra_noise PRIVATE STEPOVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# Measure vs one full-frame SGBM_3WAY on one thread (issue 10, target 2).
add_executable(measure_vs_sgbm measure_vs_sgbm.cc)
target_link_libraries(measure_vs_sgbm PRIVATE stepover_eval stepover_robust stepover_robust_pcl stepover_paper stepover_pipeline stepover_render stepover_core)
target_compile_definitions(measure_vs_sgbm PRIVATE STEPOVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
