# Built with clang (scripts/build.sh fuzz): libFuzzer + ASan + UBSan.
add_executable(fuzz_scene_parser scene_parser_fuzz.cc)
target_compile_options(fuzz_scene_parser PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_options(fuzz_scene_parser PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(fuzz_scene_parser PRIVATE stepover_render)
