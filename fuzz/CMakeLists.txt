# libFuzzer targets, built in the sanitized clang tree (scripts/build.sh sanitize): the
# readers they drive carry libFuzzer's coverage instrumentation, everything runs under
# ASan + UBSan with every error fatal.
#
# stepover_add_fuzzer(NAME SOURCE DEPS ...): fuzz_NAME, plus the ctest test fuzz/NAME
# that replays its committed corpus (fuzz/corpus/NAME/) once: a regression test.
function(stepover_add_fuzzer name source)
  add_executable(fuzz_${name} ${source})
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_SOURCE_DIR})
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
  add_dependencies(fuzz fuzz_${name})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    add_test(NAME fuzz/${name} COMMAND fuzz_${name} -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    set_tests_properties(fuzz/${name} PROPERTIES TIMEOUT 120 LABELS fuzz)
  endif()
endfunction()

# Coverage for the readers: every source of core and eval, and the scene parser.
foreach(lib stepover_core stepover_eval)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link)
endforeach()
set_source_files_properties(${CMAKE_SOURCE_DIR}/render/scene.cc TARGET_DIRECTORY stepover_render
  PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link)

add_custom_target(fuzz)
# The image readers load OpenCV's codecs from the module stepover-opencv.so (core/module.h):
# `--target fuzz` alone on a fresh tree built no module, and fuzz_gt_image aborted.
add_dependencies(fuzz stepover-opencv)
# One target per reader of user input (issue 14).
stepover_add_fuzzer(scene scene_parser_fuzz.cc stepover_render)
stepover_add_fuzzer(sweep sweep_fuzz.cc stepover_eval)
stepover_add_fuzzer(bounds bounds_fuzz.cc stepover_eval)
stepover_add_fuzzer(runs_json runs_json_fuzz.cc stepover_eval)
stepover_add_fuzzer(robot robot_fuzz.cc stepover_render)
stepover_add_fuzzer(calib_yml calib_yml_fuzz.cc stepover_core)
stepover_add_fuzzer(calib_txt calib_txt_fuzz.cc stepover_eval)
stepover_add_fuzzer(pfm pfm_fuzz.cc stepover_eval)
stepover_add_fuzzer(gt_image gt_image_fuzz.cc stepover_eval)
stepover_add_fuzzer(exr exr_fuzz.cc stepover_core)
