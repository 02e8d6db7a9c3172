# The paper's method (issue 3): its stages, one file each, and the method.
stepover_add_library(stepover_paper
  SOURCES hsi_segmentation.cc sparse_matching.cc height_from_disparity.cc triangulation.cc extents.cc
    paper_method.cc paper_debug.cc
  DEPS stepover_pipeline stepover_stereo stepover_core opencv_features2d opencv_calib3d opencv_imgproc)

# One test per stage, and end to end.
foreach(t hsi_segmentation sparse_matching triangulation paper_method)
  stepover_add_test(pipeline/paper/${t} SOURCES ${CMAKE_SOURCE_DIR}/tests/pipeline/paper/${t}_test.cc
    DEPS stepover_paper stepover_render TIMEOUT 300)
endforeach()
# Unit tests on synthetic input (no rendering).
foreach(t height_from_disparity extents)
  stepover_add_test(pipeline/paper/${t} SOURCES ${CMAKE_SOURCE_DIR}/tests/pipeline/paper/${t}_test.cc
    DEPS stepover_paper TIMEOUT 60)
endforeach()
