stepover_add_library(stepover_render
  SOURCES scene.cc
  DEPS stepover_core opencv_imgcodecs opencv_imgproc opencv_calib3d
  PRIVATE_DEPS embree TBB::tbb)
