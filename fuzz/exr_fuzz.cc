// libFuzzer target: OpenEXR depth (core/image_io.h ReadExrDepth, the depth_*.exr of a
// rendered pair) must give a depth map or an InputError; a map read must write and
// read back bit-exactly.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include "core/error.h"
#include "core/image_io.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace stepover;
  const std::string path = fuzz::WriteInput(fuzz::AsString(data, size), "depth.exr");
  cv::Mat depth;
  try {
    depth = ReadExrDepth(path);
  } catch (const InputError&) {
    return 0;
  }
  const std::string again = fuzz::ScratchDir() + "/again.exr";
  WriteExrDepth(again, depth);
  const cv::Mat back = ReadExrDepth(again);
  STEPOVER_FUZZ_EXPECT(back.size() == depth.size() && std::memcmp(back.data, depth.data, depth.total() * 4) == 0);
  return 0;
}
