# stepover_add_library(NAME SOURCES ... DEPS ...): one library per top-level folder.
function(stepover_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  if(STEPOVER_UNITY)
    set_target_properties(${name} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${STEPOVER_UNITY_BATCH})
  endif()
endfunction()

# The third-party headers every test includes, precompiled once for all the tests (their
# flags are all the same): a test file spends most of its compile time parsing them, so
# this takes a fifth to a third off the tests' compile time (gcc and clang). The libraries
# compile at -O3 (or under the sanitizers), where optimisation, not parsing, dominates:
# headers precompiled per library gained nothing there (eval/sweep.cc: 29.1 s with, 29.0 s
# without, gcc) and cost 8-10 s and 160 MB per library.
set(STEPOVER_TEST_PCH_HEADERS <algorithm> <cmath> <filesystem> <map> <memory> <optional> <string> <vector>
    <Eigen/Core> <Eigen/Geometry> <gtest/gtest.h> <nlohmann/json.hpp> <opencv2/core.hpp> <opencv2/imgproc.hpp>)

# The compile flags of test code.
function(stepover_test_flags target)
  target_include_directories(${target} PRIVATE ${CMAKE_SOURCE_DIR})
  target_compile_definitions(${target} PRIVATE
    STEPOVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    STEPOVER_REAL_DATA="${STEPOVER_REAL_DATA}"
    STEPOVER_BINARY="$<TARGET_FILE:stepover>")
  target_compile_options(${target} PRIVATE ${STEPOVER_LIGHT_OPT})
endfunction()

# stepover_add_test(module/name SOURCES ... DEPS ...): a GoogleTest binary registered
# in CTest under its module path, so that `ctest -R render/` selects a module.
function(stepover_add_test test_name)
  if(NOT STEPOVER_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  string(REPLACE "/" "_" target "test_${test_name}")
  add_executable(${target} ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  stepover_test_flags(${target})
  add_dependencies(${target} stepover)
  if(STEPOVER_PCH)
    if(NOT TARGET stepover_test_pch)
      add_library(stepover_test_pch OBJECT ${CMAKE_SOURCE_DIR}/tests/test_pch.cc)
      target_link_libraries(stepover_test_pch PRIVATE GTest::gtest opencv_core opencv_imgproc Eigen3::Eigen
                            nlohmann_json::nlohmann_json)
      stepover_test_flags(stepover_test_pch)
      target_precompile_headers(stepover_test_pch PRIVATE ${STEPOVER_TEST_PCH_HEADERS})
    endif()
    target_precompile_headers(${target} REUSE_FROM stepover_test_pch)
  endif()
  add_test(NAME ${test_name} COMMAND ${target})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  # ASan + UBSan run the same work 3-8x slower: the timeout keeps the release margin.
  if(STEPOVER_SANITIZE)
    math(EXPR ARG_TIMEOUT "${ARG_TIMEOUT} * 3")
  endif()
  set_tests_properties(${test_name} PROPERTIES TIMEOUT ${ARG_TIMEOUT}
    ENVIRONMENT "STEPOVER_TEST_TMP=${CMAKE_BINARY_DIR}/test_tmp")
  if(ARG_LABELS)
    set_tests_properties(${test_name} PROPERTIES LABELS "${ARG_LABELS}")
  endif()
endfunction()
