# The git revision is stamped at build time (cmake/StepoverRevision.cmake, run on every
# build; the header changes, and environment.cc recompiles, only when the revision does).
set(STEPOVER_REVISION_HEADER ${CMAKE_BINARY_DIR}/generated/stepover_revision.h)
add_custom_target(stepover_revision
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUTPUT=${STEPOVER_REVISION_HEADER}
          -P ${CMAKE_SOURCE_DIR}/cmake/StepoverRevision.cmake
  BYPRODUCTS ${STEPOVER_REVISION_HEADER}
  COMMENT "Stamping the git revision")

stepover_add_library(stepover_core
  SOURCES atomic_file.cc calib.cc decision.cc environment.cc error.cc geometry.cc image_io.cc jpeg_codec.cc json.cc
    module.cc png_codec.cc progress.cc robot.cc rectify.cc stereo_calibration.cc threads.cc
  DEPS opencv_core opencv_imgproc opencv_calib3d Eigen3::Eigen TBB::tbb nlohmann_json::nlohmann_json
  PRIVATE_DEPS OpenEXR::OpenEXR PNG::PNG JPEG::JPEG ${CMAKE_DL_LIBS})
# The codecs' setjmp points (png_codec.cc, jpeg_codec.cc) are in functions of their own:
# keep them out of unity batches, whose other files need not care.
set_source_files_properties(png_codec.cc jpeg_codec.cc PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
add_dependencies(stepover_core stepover_revision)
target_include_directories(stepover_core PRIVATE ${CMAKE_BINARY_DIR}/generated)
set_source_files_properties(environment.cc PROPERTIES COMPILE_DEFINITIONS
  "STEPOVER_CERES_VERSION=\"${Ceres_VERSION}\";STEPOVER_PCL_VERSION=\"${PCL_VERSION}\"")
target_include_directories(stepover_core PRIVATE ${EMBREE_INCLUDE_DIRS})

stepover_add_test(core/io SOURCES ${CMAKE_SOURCE_DIR}/tests/core/io_test.cc DEPS stepover_core)
# stepover's PNG and JPEG codecs against OpenCV's, and the formats left to OpenCV.
stepover_add_test(core/image_codecs SOURCES ${CMAKE_SOURCE_DIR}/tests/core/image_codecs_test.cc
  DEPS stepover_core PNG::PNG TIMEOUT 120)
# The module loader: a missing module's message, the built modules' tables, and the
# commands that run without any module (the program under test, with STEPOVER_MODULE_DIR).
stepover_add_test(core/module SOURCES ${CMAKE_SOURCE_DIR}/tests/core/module_test.cc DEPS stepover_core TIMEOUT 120)
stepover_add_test(core/geometry SOURCES ${CMAKE_SOURCE_DIR}/tests/core/geometry_test.cc DEPS stepover_core)
stepover_add_test(core/error SOURCES ${CMAKE_SOURCE_DIR}/tests/core/error_test.cc DEPS stepover_core TIMEOUT 60)
stepover_add_test(core/json SOURCES ${CMAKE_SOURCE_DIR}/tests/core/json_test.cc DEPS stepover_core TIMEOUT 60)
stepover_add_test(core/environment SOURCES ${CMAKE_SOURCE_DIR}/tests/core/environment_test.cc DEPS stepover_core TIMEOUT 60)
stepover_add_test(core/stats SOURCES ${CMAKE_SOURCE_DIR}/tests/core/stats_test.cc DEPS stepover_core TIMEOUT 60)
# Calibration from chessboards and rectification (they sit beside calib.h; the rectify
# test measures re-rectified pairs with both methods).
stepover_add_test(core/stereo_calibration SOURCES ${CMAKE_SOURCE_DIR}/tests/core/stereo_calibration_test.cc
  DEPS stepover_core TIMEOUT 120)
stepover_add_test(core/rectify SOURCES ${CMAKE_SOURCE_DIR}/tests/core/rectify_test.cc
  DEPS stepover_paper stepover_robust stepover_render opencv_video TIMEOUT 120)
stepover_add_test(core/threads SOURCES ${CMAKE_SOURCE_DIR}/tests/core/threads_test.cc DEPS stepover_core TIMEOUT 60)
stepover_add_test(core/robot SOURCES ${CMAKE_SOURCE_DIR}/tests/core/robot_test.cc DEPS stepover_core TIMEOUT 60)
