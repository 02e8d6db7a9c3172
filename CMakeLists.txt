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

add_compile_options(-Wall -Wextra)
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

enable_testing()
# Tests read the real data in place (never copied): $STEPOVER_REAL_DATA at configure time,
# else ../shared/data/real beside the project root, else the workplace's /work/shared (for
# a clone checked out elsewhere, /tmp say).
if(DEFINED ENV{STEPOVER_REAL_DATA} AND NOT "$ENV{STEPOVER_REAL_DATA}" STREQUAL "")
  set(_real_default "$ENV{STEPOVER_REAL_DATA}")
elseif(EXISTS "${CMAKE_SOURCE_DIR}/../shared/data/real/SOURCES.md" OR NOT EXISTS "/work/shared/data/real/SOURCES.md")
  get_filename_component(_real_default "${CMAKE_SOURCE_DIR}/../shared/data/real" ABSOLUTE)
else()
  set(_real_default "/work/shared/data/real")
endif()
set(STEPOVER_REAL_DATA "${_real_default}" CACHE PATH "Real stereo data with ground truth")
if(NOT EXISTS "${STEPOVER_REAL_DATA}/SOURCES.md")
  message(WARNING "Real stereo data not found at ${STEPOVER_REAL_DATA} (set -DSTEPOVER_REAL_DATA=...); "
                  "the real-data tests will fail.")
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
