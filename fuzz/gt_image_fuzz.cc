// libFuzzer target: the integer ground-truth loaders (eval/disparity_metrics.h
// LoadGroundTruthDisparity for Middlebury/KITTI PNG and PGM, LoadEvalMask for
// mask0nocc.png, eval/dataset.h KittiDisparityToFloat on a 16-bit PNG) must give an
// image or an InputError.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "core/error.h"
#include "core/image_io.h"
#include "eval/dataset.h"
#include "eval/disparity_metrics.h"
#include "fuzz/fuzz_util.h"

// OpenCV decodes headers that claim up to 2^30 pixels by default: cap the allocations
// (as a deployment may), so that the run explores decoding rather than the malloc limit.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  setenv("OPENCV_IO_MAX_IMAGE_PIXELS", "16777216", 1);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace stepover;
  const std::string bytes = fuzz::AsString(data, size);
  const std::string png = fuzz::WriteInput(bytes, "disp.png"), pgm = fuzz::WriteInput(bytes, "disp.pgm");
  try {
    eval::LoadGroundTruthDisparity(png, 256);  // KITTI
    eval::LoadGroundTruthDisparity(pgm, 8);    // Middlebury 2001
    const cv::Mat raw = ReadImage(png);
    if (raw.type() == CV_16UC1) eval::KittiDisparityToFloat(raw);
  } catch (const InputError&) {
  }
  try {
    eval::LoadEvalMask(png);
  } catch (const InputError&) {
  }
  return 0;
}
