# Each subcommand is a cmd_*.cc that registers itself (app/command.h).
file(GLOB STEPOVER_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cc)
add_executable(stepover main.cc ${STEPOVER_COMMANDS})
target_include_directories(stepover PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_options(stepover PRIVATE ${STEPOVER_LIGHT_OPT})  # dispatch only: the work is in the libraries
target_link_libraries(stepover PRIVATE stepover_eval stepover_robust stepover_paper stepover_stereo stepover_pipeline stepover_render stepover_core CLI11::CLI11)

# The lazily loaded modules (core/module.h), built beside the program, where it looks for
# them in a build tree: stepover-pcl.so (the robust method's PCL calls,
# pipeline/robust/robust_pcl.h) and stepover-opencv.so (OpenCV's imgcodecs for the image
# formats stepover does not decode itself, core/opencv_io.h, and the contrib peers of
# eval-real, eval/opencv_peers.h). Each links its own libraries and none of stepover's:
# their code uses stepover's headers alone (checked: no undefined symbols, outside the
# sanitizers, whose runtime the program holds). Only their entry points are exported.
add_library(stepover-pcl MODULE)
target_link_libraries(stepover-pcl PRIVATE stepover_robust_pcl)
add_library(stepover-opencv MODULE ${CMAKE_SOURCE_DIR}/core/opencv_io_module.cc ${CMAKE_SOURCE_DIR}/eval/opencv_peers_module.cc)
target_include_directories(stepover-opencv PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(stepover-opencv PRIVATE opencv_core opencv_imgproc opencv_calib3d opencv_imgcodecs opencv_ximgproc
                      opencv_stereo Eigen3::Eigen nlohmann_json::nlohmann_json)
foreach(module stepover-pcl stepover-opencv)
  set_target_properties(${module} PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
                        CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  if(NOT STEPOVER_SANITIZE AND NOT STEPOVER_FUZZ)
    target_link_options(${module} PRIVATE LINKER:-z,defs)
  endif()
  add_dependencies(stepover ${module})  # building the program builds what it loads
endforeach()
