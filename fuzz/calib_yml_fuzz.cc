// libFuzzer target: calib.yml (core/calib.h ReadCalibYml, OpenCV FileStorage) must give
// a calibration or an InputError; an accepted calibration must write and read back.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/calib.h"
#include "core/error.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace stepover;
  const std::string path = fuzz::WriteInput(fuzz::AsString(data, size), "calib.yml");
  StereoCalib c;
  try {
    c = ReadCalibYml(path);
  } catch (const InputError&) {
    return 0;
  }
  const std::string again = fuzz::ScratchDir() + "/again.yml";
  WriteCalibYml(again, c);
  try {
    ReadCalibYml(again);
  } catch (const InputError& e) {
    std::fprintf(stderr, "calib.yml written from an accepted one does not read back: %s\n", e.what());
    std::abort();
  }
  return 0;
}
