// The object the tests' precompiled header is built with (cmake/StepoverHelpers.cmake
// stepover_add_test): every test reuses it, so its flags are the tests' flags.
