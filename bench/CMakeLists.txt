
# Render benchmark (issue 2): renderer vs Embree alone (streams and one ray at a time).
add_executable(render_bench render_bench.cc)
target_link_libraries(render_bench PRIVATE stepover_render stepover_core embree TBB::tbb benchmark::benchmark)
target_compile_definitions(render_bench PRIVATE STEPOVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
