// libFuzzer target: Middlebury calib.txt (eval/real_stereo.h ReadMiddleburyCalibTxt, as
// eval-real and `stepover stereo --calib` read it) must give a calibration or an
// InputError; an accepted one must write (core/calib.h WriteCalibTxt) and read back.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/calib.h"
#include "core/error.h"
#include "eval/real_stereo.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace stepover;
  const std::string path = fuzz::WriteInput(fuzz::AsString(data, size), "calib.txt");
  eval::MiddleburyCalib mc;
  try {
    mc = eval::ReadAnyCalib(path);
  } catch (const InputError&) {
    return 0;
  }
  const std::string again = fuzz::ScratchDir() + "/again.txt";
  WriteCalibTxt(again, mc.calib, mc.ndisp);
  try {
    eval::ReadMiddleburyCalibTxt(again);
  } catch (const InputError& e) {
    std::fprintf(stderr, "calib.txt written from an accepted one does not read back: %s\n", e.what());
    std::abort();
  }
  return 0;
}
