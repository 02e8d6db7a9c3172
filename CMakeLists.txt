cmake_minimum_required(VERSION 3.20)
# VTK (pulled in by PCL's config) needs the C language enabled.
project(stepover VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(STEPOVER_SANITIZE "Build with AddressSanitizer (+ LeakSanitizer) and UBSan, every error fatal" OFF)
option(STEPOVER_FUZZ "Also build the libFuzzer targets (clang; with STEPOVER_SANITIZE: one tree for both)" OFF)
option(STEPOVER_BENCH "Build the Google Benchmark targets" ON)
option(STEPOVER_PCH "Precompile the third-party headers the tests include (cmake/StepoverHelpers.cmake)" ON)
# A library's sources compile in batches of STEPOVER_UNITY_BATCH, one translation unit
# each (CMake's unity build): the third-party headers (OpenCV, Eigen, PCL, Ceres) are
# parsed once per batch, not once per file. A fresh release build of the libraries: 198 s
# -> 116 s wall on 2 cores. Names in a file's anonymous namespace must therefore be unique
# within its library.
option(STEPOVER_UNITY "Compile each library's sources in batches (unity build)" ON)
set(STEPOVER_UNITY_BATCH 4 CACHE STRING "Sources per unity batch (STEPOVER_UNITY)")
# The test files of a module (core, render, pipeline/robust, ...) compile into one
# executable, in batches of STEPOVER_UNITY_TESTS_BATCH files per translation unit: gtest's,
# OpenCV's and Eigen's templates are instantiated and compiled once per batch, not once
# per file. Each file keeps its CTest test, which runs the module's executable with a
# --gtest_filter of that file's suites (cmake/StepoverHelpers.cmake stepover_add_test): a
# suite name must be unique within its module. A fresh release build's test objects at
# -j1: 330 -> 117-136 CPU seconds (batches of 2: 226, of 4: 157), the test links 26 -> 7
# s. OFF: one executable per test file.
option(STEPOVER_UNITY_TESTS "Compile each module's test files into one executable, in batches (unity build)" ON)
set(STEPOVER_UNITY_TESTS_BATCH 6 CACHE STRING "Test files per unity batch (STEPOVER_UNITY_TESTS)")
option(STEPOVER_TESTS "Build the test suite (needs the real stereo data, see STEPOVER_REAL_DATA)" ON)

add_compile_options(-Wall -Wextra)
# Link with lld where the compiler can (Debian's `lld`, scripts/setup.sh): the test binaries
# pull in OpenCV, PCL, VTK and Ceres, and ld.bfd spent 100 of a sanitizer build's 500 s
# wall linking them (lld: 20 s). STEPOVER_LLD=OFF keeps the default linker.
option(STEPOVER_LLD "Link with lld (-fuse-ld=lld) when the compiler accepts it" ON)
if(STEPOVER_LLD)
  include(CheckLinkerFlag)
  check_linker_flag(CXX -fuse-ld=lld STEPOVER_HAVE_LLD)
  if(STEPOVER_HAVE_LLD)
    add_link_options(-fuse-ld=lld)
  endif()
endif()
# No path of the building machine in the binaries: __FILE__ (OpenCV's CV_Assert, the check
# macros) and debug info name the sources relative to the project root.
add_compile_options(-ffile-prefix-map=${CMAKE_SOURCE_DIR}/=)
if(STEPOVER_SANITIZE OR STEPOVER_FUZZ)
  # Eigen turns off "malloc is already aligned" under ASan and then frees with its own
  # handmade scheme, which does not match the plain malloc of the prebuilt PCL that
  # allocated the memory; glibc's malloc is 16-byte aligned on x86-64, so keep it on.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  # Undefined behaviour is fatal, never only printed.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(STEPOVER_FUZZ AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "stepover: STEPOVER_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++-14 "
                      "(Debian package clang-14), as scripts/build.sh sanitize does.")
endif()
# Test code and the command-line shell compile at -O1 (they parse arguments and compare
# numbers; the libraries they call keep the build's -O): a third off their compile time.
set(STEPOVER_LIGHT_OPT -O1)

include(cmake/StepoverDependencies.cmake)
include(cmake/StepoverHelpers.cmake)

if(STEPOVER_TESTS)
  enable_testing()
  # Tests read the real data in place (never copied): $STEPOVER_REAL_DATA at configure
  # time, else ../shared/data/real beside the project root.
  if(DEFINED ENV{STEPOVER_REAL_DATA} AND NOT "$ENV{STEPOVER_REAL_DATA}" STREQUAL "")
    set(_real_default "$ENV{STEPOVER_REAL_DATA}")
  else()
    get_filename_component(_real_default "${CMAKE_SOURCE_DIR}/../shared/data/real" ABSOLUTE)
  endif()
  set(STEPOVER_REAL_DATA "${_real_default}" CACHE PATH "Real stereo data with ground truth (the tests read it in place)")
  if(NOT EXISTS "${STEPOVER_REAL_DATA}/SOURCES.md")
    message(FATAL_ERROR "stepover: the real stereo data the tests read was not found: no SOURCES.md in "
                        "'${STEPOVER_REAL_DATA}'. Point the environment variable STEPOVER_REAL_DATA (or "
                        "-DSTEPOVER_REAL_DATA=DIR) at the folder described in shared/data/real/SOURCES.md, "
                        "or configure with -DSTEPOVER_TESTS=OFF to build without the tests.")
  endif()
endif()

add_subdirectory(core)
add_subdirectory(render)
add_subdirectory(pipeline)
add_subdirectory(eval)
add_subdirectory(app)
if(STEPOVER_FUZZ)
  add_subdirectory(fuzz)
endif()
if(STEPOVER_BENCH)
  add_subdirectory(bench)
endif()

# Installation: the program and the data it ships, found at run time from the
# executable's path (core/environment.h DataDir): <prefix>/bin/stepover,
# <prefix>/lib/stepover/*.so and <prefix>/share/stepover/{scenes, eval/bounds}.
include(GNUInstallDirs)
install(TARGETS stepover RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The modules the program loads on first use (core/module.h), where it looks for them:
# <prefix>/lib/stepover (not the multiarch library folder: the program finds it from its
# own path, ../lib/stepover).
install(TARGETS stepover-pcl stepover-opencv LIBRARY DESTINATION lib/stepover)
install(DIRECTORY scenes/ DESTINATION ${CMAKE_INSTALL_DATADIR}/stepover/scenes)
install(DIRECTORY eval/bounds/ DESTINATION ${CMAKE_INSTALL_DATADIR}/stepover/eval/bounds)
install(FILES README.md eval/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})

# `cpack -G DEB` in the build folder: a Debian package, its dependencies from the
# libraries the binary links (dpkg-shlibdeps).
set(CPACK_PACKAGE_NAME stepover)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Measure box obstacles from calibrated stereo; render and evaluate stereo datasets")
set(CPACK_PACKAGE_CONTACT "stepover maintainers <stepover@localhost>")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS gnuplot-nox)  # `eval` plots (skipped with a warning without it)
set(CPACK_STRIP_FILES ON)
include(CPack)
