stepover_add_library(stepover_pipeline
  SOURCES measurement.cc rectify.cc
  DEPS stepover_core opencv_features2d opencv_calib3d opencv_imgproc)
