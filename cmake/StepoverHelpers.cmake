# stepover_add_library(NAME SOURCES ... DEPS ...): one library per top-level folder.
function(stepover_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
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
  target_compile_definitions(${target} PRIVATE
    STEPOVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    STEPOVER_REAL_DATA="${STEPOVER_REAL_DATA}"
    STEPOVER_BINARY="$<TARGET_FILE:stepover>")
  add_dependencies(${target} stepover)
  target_compile_options(${target} PRIVATE ${STEPOVER_LIGHT_OPT})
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
