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

# The GoogleTest filter that selects exactly the tests of `source` (a test file) into
# `out_var`: Suite.* for TEST and TEST_F, Prefix/Suite.* for each INSTANTIATE_TEST_SUITE_P
# of a TEST_P suite, Suite/* for TYPED_TEST, Prefix/Suite/* for each
# INSTANTIATE_TYPED_TEST_SUITE_P; the suites themselves (plain names) into `suites_var`.
function(stepover_test_filter source out_var suites_var)
  file(READ "${source}" text)
  set(ws "[ \t\r\n]*")
  set(id "[A-Za-z_][A-Za-z_0-9]*")
  set(patterns "")
  set(suites "")
  string(REGEX MATCHALL "(^|\n)[ \t]*(TEST|TEST_F|TYPED_TEST|TEST_P|TYPED_TEST_P)${ws}\\(${ws}${id}" hits "${text}")
  set(param "")
  set(typed_p "")
  foreach(hit IN LISTS hits)
    string(REGEX MATCH "(TEST|TEST_F|TYPED_TEST|TEST_P|TYPED_TEST_P)${ws}\\(${ws}(${id})$" _ "${hit}")
    set(macro "${CMAKE_MATCH_1}")
    set(suite "${CMAKE_MATCH_2}")
    list(APPEND suites "${suite}")
    if(macro STREQUAL "TEST" OR macro STREQUAL "TEST_F")
      list(APPEND patterns "${suite}.*")
    elseif(macro STREQUAL "TYPED_TEST")
      list(APPEND patterns "${suite}/*")
    elseif(macro STREQUAL "TEST_P")
      list(APPEND param "${suite}")
    else()
      list(APPEND typed_p "${suite}")
    endif()
  endforeach()
  string(REGEX MATCHALL "INSTANTIATE_(TEST|TYPED_TEST)_(SUITE|CASE)_P${ws}\\(${ws}[A-Za-z_0-9]*${ws},${ws}${id}" hits "${text}")
  foreach(hit IN LISTS hits)
    string(REGEX MATCH "INSTANTIATE_(TEST|TYPED_TEST)_(SUITE|CASE)_P${ws}\\(${ws}([A-Za-z_0-9]*)${ws},${ws}(${id})$" _ "${hit}")
    set(kind "${CMAKE_MATCH_1}")
    set(prefix "${CMAKE_MATCH_3}")
    set(suite "${CMAKE_MATCH_4}")
    if(prefix STREQUAL "")
      set(name "${suite}")
    else()
      set(name "${prefix}/${suite}")
    endif()
    if(kind STREQUAL "TEST" AND suite IN_LIST param)
      list(APPEND patterns "${name}.*")
    elseif(kind STREQUAL "TYPED_TEST" AND suite IN_LIST typed_p)
      list(APPEND patterns "${name}/*")
    else()
      message(FATAL_ERROR "stepover: ${source} instantiates ${suite}, which is not a TEST_P / TYPED_TEST_P suite of the file")
    endif()
  endforeach()
  list(REMOVE_DUPLICATES patterns)
  list(REMOVE_DUPLICATES suites)
  if(NOT patterns)
    message(FATAL_ERROR "stepover: no GoogleTest suite found in ${source} (TEST, TEST_F, TEST_P with "
                        "INSTANTIATE_TEST_SUITE_P, TYPED_TEST, TYPED_TEST_P with INSTANTIATE_TYPED_TEST_SUITE_P)")
  endif()
  list(JOIN patterns ":" filter)
  set(${out_var} "${filter}" PARENT_SCOPE)
  set(${suites_var} "${suites}" PARENT_SCOPE)
endfunction()

# The executable that holds test `test_name`'s tests, into `out_var` (for more CTest tests
# on the same file with another --gtest_filter).
function(stepover_test_executable test_name out_var)
  get_property(target GLOBAL PROPERTY "STEPOVER_TEST_EXECUTABLE_${test_name}")
  if(NOT target)
    message(FATAL_ERROR "stepover: no test ${test_name} (stepover_add_test it first)")
  endif()
  set(${out_var} ${target} PARENT_SCOPE)
endfunction()

# The test executable `target`: the tests' main, flags and precompiled header.
function(stepover_add_test_executable target)
  add_executable(${target} ${ARGN})
  # The tests read and write images with OpenCV's imgcodecs to check stepover's own
  # codecs and files against it (the program does not link it, core/image_codecs.h).
  target_link_libraries(${target} PRIVATE GTest::gtest GTest::gtest_main opencv_imgcodecs)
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
endfunction()

# stepover_add_test(module/name SOURCES file DEPS ... [TIMEOUT s] [LABELS ...] [FILTER f]):
# the GoogleTest file's tests, registered in CTest under its module path, so that
# `ctest -R render/` selects a module. FILTER (a --gtest_filter over the file's suites)
# runs only those tests: GTEST_FILTER in the test's environment.
#
# STEPOVER_UNITY_TESTS: the files of one module (the test name's folder: core,
# pipeline/robust, ...) go into one executable, test_<module>, compiled in batches of
# STEPOVER_UNITY_TESTS_BATCH files, linking every file's DEPS; each CTest test runs it with
# a --gtest_filter of its own file's suites (stepover_test_filter). A suite name must
# therefore be unique within its module (checked here), and after the link
# cmake/StepoverCheckTestFilters.cmake checks that every test of the executable is
# selected by exactly one file's filter. Otherwise one executable per file,
# test_<module>_<name>.
function(stepover_add_test test_name)
  if(NOT STEPOVER_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "TIMEOUT;FILTER" "SOURCES;DEPS;LABELS" ${ARGN})
  if(STEPOVER_UNITY_TESTS)
    list(LENGTH ARG_SOURCES n)
    if(NOT n EQUAL 1)
      message(FATAL_ERROR "stepover: test ${test_name}: one source file per test with STEPOVER_UNITY_TESTS "
                          "(its suites make the test's --gtest_filter)")
    endif()
    get_filename_component(module "${test_name}" DIRECTORY)
    string(REPLACE "/" "_" target "test_${module}")
    stepover_test_filter("${ARG_SOURCES}" filter suites)
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${ARG_SOURCES})  # new suites, new filter
    if(ARG_FILTER)
      # The test's own filter must stay within its file.
      string(REPLACE ":" ";" own "${ARG_FILTER}")
      foreach(pattern IN LISTS own)
        string(REGEX MATCH "^-?([^./]*)" _ "${pattern}")
        if(NOT CMAKE_MATCH_1 IN_LIST suites)
          message(FATAL_ERROR "stepover: test ${test_name}: FILTER ${pattern} names no suite of ${ARG_SOURCES}")
        endif()
      endforeach()
    endif()
    if(NOT TARGET ${target})
      stepover_add_test_executable(${target})
      set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${STEPOVER_UNITY_TESTS_BATCH})
      set(list_file "${CMAKE_BINARY_DIR}/test_filters/${target}.txt")
      file(WRITE "${list_file}" "")
      add_custom_command(TARGET ${target} POST_BUILD
        COMMAND ${CMAKE_COMMAND} -DEXECUTABLE=$<TARGET_FILE:${target}> -DFILTERS=${list_file}
                -P ${CMAKE_SOURCE_DIR}/cmake/StepoverCheckTestFilters.cmake
        VERBATIM)
      set_property(GLOBAL PROPERTY "STEPOVER_TEST_FILTER_LIST_${target}" "${list_file}")
    endif()
    # A suite in two files of one executable would run in both files' tests.
    foreach(suite IN LISTS suites)
      get_property(owner GLOBAL PROPERTY "STEPOVER_TEST_SUITE_${target}_${suite}")
      if(owner)
        message(FATAL_ERROR "stepover: the GoogleTest suite ${suite} is in ${owner} and ${ARG_SOURCES}, both "
                            "in ${target} (STEPOVER_UNITY_TESTS): rename one")
      endif()
      set_property(GLOBAL PROPERTY "STEPOVER_TEST_SUITE_${target}_${suite}" "${ARG_SOURCES}")
    endforeach()
    get_property(list_file GLOBAL PROPERTY "STEPOVER_TEST_FILTER_LIST_${target}")
    file(APPEND "${list_file}" "${test_name} ${filter}\n")
    target_sources(${target} PRIVATE ${ARG_SOURCES})
    target_link_libraries(${target} PRIVATE ${ARG_DEPS})
    if(ARG_FILTER)
      set(filter "${ARG_FILTER}")
    endif()
    add_test(NAME ${test_name} COMMAND ${target} --gtest_filter=${filter})
  else()
    string(REPLACE "/" "_" target "test_${test_name}")
    stepover_add_test_executable(${target} ${ARG_SOURCES})
    target_link_libraries(${target} PRIVATE ${ARG_DEPS})
    add_test(NAME ${test_name} COMMAND ${target})
  endif()
  set_property(GLOBAL PROPERTY "STEPOVER_TEST_EXECUTABLE_${test_name}" ${target})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  # ASan + UBSan run the same work 3-8x slower: the timeout keeps the release margin.
  if(STEPOVER_SANITIZE)
    math(EXPR ARG_TIMEOUT "${ARG_TIMEOUT} * 3")
  endif()
  set(environment "STEPOVER_TEST_TMP=${CMAKE_BINARY_DIR}/test_tmp")
  if(ARG_FILTER)
    list(APPEND environment "GTEST_FILTER=${ARG_FILTER}")
  endif()
  set_tests_properties(${test_name} PROPERTIES TIMEOUT ${ARG_TIMEOUT} ENVIRONMENT "${environment}")
  if(ARG_LABELS)
    set_tests_properties(${test_name} PROPERTIES LABELS "${ARG_LABELS}")
  endif()
endfunction()
