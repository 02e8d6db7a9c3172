stepover_add_library(stepover_render
  SOURCES scene.cc camera_rig.cc embree_scene.cc textures.cc renderer.cc sensor.cc ground_truth.cc stereo_pair.cc
  DEPS stepover_core opencv_imgcodecs opencv_imgproc opencv_calib3d
  PRIVATE_DEPS embree TBB::tbb)
