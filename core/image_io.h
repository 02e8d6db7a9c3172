#pragma once
// Image files of the contract: PNG (8/16-bit, libpng: core/image_codecs.h), Middlebury
// PFM, OpenEXR float depth; every other format through OpenCV's imgcodecs, loaded on
// first use (core/opencv_io.h). Every writer is atomic (temporary file + rename).
#include <string>

#include <opencv2/core.hpp>

namespace stepover {

// Writes any OpenCV-encodable image (extension picks the format; PNG for 16-bit).
void WriteImageAtomic(const std::string& path, const cv::Mat& image);
// Reads an image as cv::imread(path, flags) does (default: unchanged, bit depth and
// channels kept); InputError if unreadable.
cv::Mat ReadImage(const std::string& path, int flags = -1 /* cv::IMREAD_UNCHANGED */);
// ReadImage, or an empty image where cv::imread gives one (missing, unreadable).
cv::Mat TryReadImage(const std::string& path, int flags);

// Middlebury PFM: single channel float32 ("Pf"), little-endian (negative scale),
// rows stored bottom to top. `image` is CV_32FC1, top row first; inf = unknown.
void WritePfm(const std::string& path, const cv::Mat& image);
cv::Mat ReadPfm(const std::string& path);

// OpenEXR float32 depth in two channels with the same values: "Y" (what OpenCV's
// imread(IMREAD_UNCHANGED) reads) and "Z" (by name); top row first; inf where nothing was hit.
// The reader takes "Z", else "Y".
void WriteExrDepth(const std::string& path, const cv::Mat& depth);
cv::Mat ReadExrDepth(const std::string& path);

}  // namespace stepover
