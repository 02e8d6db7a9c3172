stepover_add_library(stepover_pipeline
  SOURCES measurement.cc rectify.cc stereo_calibration.cc
  DEPS stepover_core opencv_features2d opencv_calib3d opencv_imgproc)

stepover_add_test(pipeline/stereo_calibration SOURCES ${CMAKE_SOURCE_DIR}/tests/pipeline/stereo_calibration_test.cc
  DEPS stepover_pipeline TIMEOUT 120)
