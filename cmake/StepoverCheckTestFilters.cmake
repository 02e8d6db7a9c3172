# After the link of a test executable that holds several test files (STEPOVER_UNITY_TESTS,
# cmake/StepoverHelpers.cmake): every GoogleTest test it holds is selected by exactly one
# file's filter, and every file's filter selects at least one, so that the CTest tests run
# all the tests, each once. Otherwise the executable is removed and the build fails.
#   cmake -DEXECUTABLE=path -DFILTERS=file -P StepoverCheckTestFilters.cmake
# FILTERS holds a line per file: "<ctest name> <gtest filter>" (positive patterns only).
cmake_minimum_required(VERSION 3.20)

function(fail message)
  file(REMOVE "${EXECUTABLE}")
  message(FATAL_ERROR "stepover: ${EXECUTABLE}: ${message}")
endfunction()

# Listing the tests runs only the static initialisers: no leak report from third-party
# libraries' (scripts/lsan.supp is for the test runs).
set(ENV{ASAN_OPTIONS} "detect_leaks=0")
execute_process(COMMAND "${EXECUTABLE}" --gtest_list_tests OUTPUT_VARIABLE listing RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  fail("--gtest_list_tests exited with ${rc}")
endif()

# The listing: "Suite." lines, each followed by its "  Name" lines (a "  # ..." comment
# after a parameterised or typed test).
string(REPLACE "\n" ";" lines "${listing}")
set(tests "")
set(suite "")
foreach(line IN LISTS lines)
  if(line MATCHES "^([^ #][^ ]*\\.)")
    set(suite "${CMAKE_MATCH_1}")
  elseif(line MATCHES "^  ([^ ]+)" AND suite)
    list(APPEND tests "${suite}${CMAKE_MATCH_1}")
  endif()
endforeach()
if(NOT tests)
  fail("no test listed")
endif()

# A GoogleTest pattern (* any string, ? one character) as an anchored regex.
function(pattern_regex pattern out_var)
  string(REGEX REPLACE "([][.+^$()|\\\\{}])" "\\\\\\1" re "${pattern}")
  string(REPLACE "*" ".*" re "${re}")
  string(REPLACE "?" "." re "${re}")
  set(${out_var} "^${re}$" PARENT_SCOPE)
endfunction()

file(STRINGS "${FILTERS}" entries)
set(owners "")
foreach(entry IN LISTS entries)
  if(NOT entry MATCHES "^([^ ]+) (.+)$")
    fail("bad line in ${FILTERS}: ${entry}")
  endif()
  set(name "${CMAKE_MATCH_1}")
  string(REPLACE ":" ";" patterns "${CMAKE_MATCH_2}")
  set(regexes "")
  foreach(pattern IN LISTS patterns)
    pattern_regex("${pattern}" re)
    list(APPEND regexes "${re}")
  endforeach()
  set(matched 0)
  set(i 0)
  foreach(test IN LISTS tests)
    foreach(re IN LISTS regexes)
      if(test MATCHES "${re}")
        if(DEFINED owner_${i})
          fail("${test} is selected by the filters of both ${owner_${i}} and ${name}")
        endif()
        set(owner_${i} "${name}")
        math(EXPR matched "${matched} + 1")
        break()
      endif()
    endforeach()
    math(EXPR i "${i} + 1")
  endforeach()
  if(matched EQUAL 0)
    fail("the filter of ${name} selects no test (re-run cmake if its file changed)")
  endif()
endforeach()
set(i 0)
foreach(test IN LISTS tests)
  if(NOT DEFINED owner_${i})
    fail("${test} is selected by no file's filter (re-run cmake if a test file changed)")
  endif()
  math(EXPR i "${i} + 1")
endforeach()
