# Dense stereo: the ZNCC and sub-pixel kernels, the matching images, region growing and
# the SGBM wrapper (the paper's dense matcher and the robust method's).
stepover_add_library(stepover_stereo
  SOURCES image_noise.cc matching_image.cc region_growing.cc sgbm_disparity.cc zncc.cc
  DEPS stepover_core opencv_calib3d opencv_imgproc)

stepover_add_test(pipeline/stereo/region_growing SOURCES ${CMAKE_SOURCE_DIR}/tests/pipeline/stereo/region_growing_test.cc
  DEPS stepover_paper stepover_render TIMEOUT 300)
stepover_add_test(pipeline/stereo/kernels SOURCES ${CMAKE_SOURCE_DIR}/tests/pipeline/stereo/kernels_test.cc
  DEPS stepover_stereo TIMEOUT 60)
stepover_add_test(pipeline/stereo/sgbm_disparity SOURCES ${CMAKE_SOURCE_DIR}/tests/pipeline/stereo/sgbm_disparity_test.cc
  DEPS stepover_stereo TIMEOUT 60)
stepover_add_test(pipeline/stereo/image_noise SOURCES ${CMAKE_SOURCE_DIR}/tests/pipeline/stereo/image_noise_test.cc
  DEPS stepover_stereo TIMEOUT 60)
