# Each subcommand is a cmd_*.cc that registers itself (app/command.h).
file(GLOB STEPOVER_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cc)
add_executable(stepover main.cc ${STEPOVER_COMMANDS})
target_include_directories(stepover PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_options(stepover PRIVATE ${STEPOVER_LIGHT_OPT})  # dispatch only: the work is in the libraries
target_link_libraries(stepover PRIVATE stepover_eval stepover_robust stepover_paper stepover_stereo stepover_pipeline stepover_render stepover_core CLI11::CLI11)
