// libFuzzer target: PFM (core/image_io.h ReadPfm, and LoadGroundTruthDisparity's .pfm
// branch) must give an image or an InputError; an image read must write and read back
// bit-exactly.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include "core/error.h"
#include "core/image_io.h"
#include "eval/disparity_metrics.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace stepover;
  const std::string path = fuzz::WriteInput(fuzz::AsString(data, size), "disp.pfm");
  cv::Mat img;
  try {
    img = ReadPfm(path);
    eval::LoadGroundTruthDisparity(path);
  } catch (const InputError&) {
    return 0;
  }
  const std::string again = fuzz::ScratchDir() + "/again.pfm";
  WritePfm(again, img);
  const cv::Mat back = ReadPfm(again);
  STEPOVER_FUZZ_EXPECT(back.size() == img.size() && std::memcmp(back.data, img.data, img.total() * 4) == 0);
  return 0;
}
