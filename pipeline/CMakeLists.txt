# The measurement interface both methods share (StereoInput in, Measurement out) and
# what their --debug output has in common; the stereo kernels and the two methods are
# sub-modules, each its own library: stereo <- paper <- robust.
stepover_add_library(stepover_pipeline
  SOURCES debug_output.cc measurement.cc stereo_input.cc
  DEPS stepover_core opencv_imgproc)

stepover_add_test(pipeline/stereo_input SOURCES ${CMAKE_SOURCE_DIR}/tests/pipeline/stereo_input_test.cc
  DEPS stepover_pipeline TIMEOUT 60)

add_subdirectory(stereo)
add_subdirectory(paper)
add_subdirectory(robust)
