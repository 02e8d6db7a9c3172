#pragma once
// OpenCV's imgcodecs for every image format stepover does not decode itself (TIFF, BMP,
// PPM / PGM, WebP, JPEG files, ...): reached through the lazily loaded module
// stepover-opencv.so (core/module.h), so that the program does not load imgcodecs and
// its hundred libraries unless a run reads or writes such a file.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace stepover {

// The module's table (core/opencv_io_module.cc): OpenCV's own functions.
struct OpencvIoApi {
  cv::Mat (*imread)(const std::string& path, int flags);
  bool (*imencode)(const std::string& ext, const cv::Mat& image, std::vector<unsigned char>* buf);
};

// The table, the module loaded on first use; std::runtime_error if it cannot be found.
const OpencvIoApi& OpencvIo();

}  // namespace stepover
