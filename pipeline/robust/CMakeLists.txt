# The robust method (issue 4). PCL and Ceres stay out of its headers, and their usage
# requirements (PCL drags in VTK, Qt and Boost include dirs and definitions) reach only
# the files that include them: each group is an object library of its own.
# The calls into PCL (robust_pcl_module.cc) go into the module stepover-pcl.so
# (app/CMakeLists.txt), which the program loads on first use (robust_pcl.h); a program
# that links this object library itself (a test, a benchmark) needs no module. Its code
# calls nothing of stepover's libraries (header-only code alone), so that the module
# holds no second copy of them; position-independent, for the module.
add_library(stepover_robust_pcl OBJECT robust_pcl_module.cc)
target_include_directories(stepover_robust_pcl PUBLIC ${CMAKE_SOURCE_DIR} PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(stepover_robust_pcl PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(stepover_robust_pcl PRIVATE opencv_core Eigen3::Eigen nlohmann_json::nlohmann_json ${PCL_LIBRARIES})
# The module exports its entry point alone (robust_pcl_module.cc).
set_target_properties(stepover_robust_pcl PROPERTIES POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden
                      VISIBILITY_INLINES_HIDDEN ON)

add_library(stepover_robust_ceres OBJECT box_fit.cc refine_triangulation.cc floor_model.cc)
target_include_directories(stepover_robust_ceres PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(stepover_robust_ceres PUBLIC stepover_paper stepover_core PRIVATE Ceres::ceres)
if(STEPOVER_UNITY)
  set_target_properties(stepover_robust_pcl stepover_robust_ceres PROPERTIES UNITY_BUILD ON
                        UNITY_BUILD_BATCH_SIZE ${STEPOVER_UNITY_BATCH})
endif()

stepover_add_library(stepover_robust
  SOURCES robust_method.cc prior_floor.cc robust_debug.cc geometry_method.cc box_result.cc obstacle_mask.cc box_edges.cc collapsed_depth.cc photo_refine.cc
    point_cloud.cc floor_fit.cc obstacle_cluster.cc robust_pcl.cc
  DEPS stepover_paper stepover_stereo stepover_pipeline stepover_core opencv_imgproc
  PRIVATE_DEPS stepover_robust_ceres ${CMAKE_DL_LIBS})

# Box dimensions clean/noisy, fitted floor, yawed box, no box + CLI.
foreach(t robust_box robust_floor robust_yaw robust_nobox geometry photo_refine)
  stepover_add_test(pipeline/robust/${t} SOURCES ${CMAKE_SOURCE_DIR}/tests/pipeline/robust/${t}_test.cc
    DEPS stepover_robust stepover_render TIMEOUT 180)
endforeach()
# Unit tests on synthetic input (no rendering). The PCL stages' tests link the PCL calls
# themselves (stepover_robust_pcl; the other test programs load stepover-pcl.so).
foreach(t point_cloud obstacle_cluster box_fit floor_model prior_floor obstacle_mask box_edges free_space)
  set(pcl "")
  if(t STREQUAL "point_cloud" OR t STREQUAL "obstacle_cluster")
    set(pcl stepover_robust_pcl)
  endif()
  stepover_add_test(pipeline/robust/${t} SOURCES ${CMAKE_SOURCE_DIR}/tests/pipeline/robust/${t}_test.cc
    DEPS stepover_robust ${pcl} TIMEOUT 60)
endforeach()
