// The image-format half of the module stepover-opencv.so (core/opencv_io.h): OpenCV's
// imgcodecs, for the formats stepover does not decode itself.
#include <opencv2/imgcodecs.hpp>

#include "core/opencv_io.h"

namespace {

cv::Mat Read(const std::string& path, int flags) { return cv::imread(path, flags); }

bool Encode(const std::string& ext, const cv::Mat& image, std::vector<unsigned char>* buf) {
  return cv::imencode(ext, image, *buf);
}

const stepover::OpencvIoApi kApi{Read, Encode};

}  // namespace

extern "C" __attribute__((visibility("default"))) const void* stepover_opencv_io_api() { return &kApi; }
