stepover_add_library(stepover_pipeline
  SOURCES measurement.cc rectify.cc stereo_calibration.cc
    stereo_input.cc hsi_segmentation.cc sparse_matching.cc region_growing.cc height_from_disparity.cc
    triangulation.cc extents.cc paper_method.cc debug_output.cc matching_image.cc
    sgbm_disparity.cc point_cloud.cc floor_fit.cc obstacle_cluster.cc box_fit.cc refine_triangulation.cc
    robust_method.cc robust_debug.cc
  DEPS stepover_core opencv_features2d opencv_calib3d opencv_imgproc)
# The robust method (issue 4): PCL and Ceres stay private (only its .cc files include them).
target_link_libraries(stepover_pipeline PRIVATE ${PCL_LIBRARIES} Ceres::ceres)
target_include_directories(stepover_pipeline PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(stepover_pipeline PRIVATE ${PCL_DEFINITIONS})

stepover_add_test(pipeline/stereo_calibration SOURCES ${CMAKE_SOURCE_DIR}/tests/pipeline/stereo_calibration_test.cc
  DEPS stepover_pipeline TIMEOUT 120)
stepover_add_test(pipeline/rectify SOURCES ${CMAKE_SOURCE_DIR}/tests/pipeline/rectify_test.cc
  DEPS stepover_pipeline stepover_render opencv_video TIMEOUT 120)
stepover_add_test(pipeline/stereo_input SOURCES ${CMAKE_SOURCE_DIR}/tests/pipeline/stereo_input_test.cc
  DEPS stepover_pipeline TIMEOUT 60)
# The paper's method (issue 3): one test per stage, and end to end.
foreach(t hsi_segmentation sparse_matching region_growing triangulation paper_method)
  stepover_add_test(pipeline/${t} SOURCES ${CMAKE_SOURCE_DIR}/tests/pipeline/${t}_test.cc
    DEPS stepover_pipeline stepover_render TIMEOUT 300)
endforeach()
# The robust method (issue 4): box dimensions clean/noisy, fitted floor, yawed box, no box + CLI.
foreach(t robust_box robust_floor robust_yaw robust_nobox)
  stepover_add_test(pipeline/${t} SOURCES ${CMAKE_SOURCE_DIR}/tests/pipeline/${t}_test.cc
    DEPS stepover_pipeline stepover_render TIMEOUT 180)
endforeach()
