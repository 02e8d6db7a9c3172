#pragma once
// PNG and JPEG in memory through libpng and libjpeg(-turbo) directly, not OpenCV's
// imgcodecs: that library drags GDAL, GDCM and a hundred more shared libraries into
// every process that links it (core/module.h). Both mirror OpenCV 4.6's codecs
// (modules/imgcodecs/src/grfmt_png.cpp, grfmt_jpeg.cpp) call for call, on the same
// system libraries, so that files and pixels stay byte-identical to what
// cv::imencode / cv::imread gave: OpenCV's BGR / BGRA channel order in memory, its
// type for each imread flag, its encoder settings.
#include <cstddef>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace stepover {

// Whether `data` starts with the PNG signature.
bool IsPng(const unsigned char* data, size_t size);

// Encodes `image` (CV_8U or CV_16U; 1, 3 or 4 channels: grey, BGR, BGRA) as
// cv::imencode(".png") does with no parameters: zlib level 1 (Z_BEST_SPEED), the Sub
// filter and the RLE strategy. Returns false, writing nothing, for any other type.
bool EncodePng(const cv::Mat& image, std::vector<unsigned char>* out);

// Decodes a PNG as cv::imread(path, flags) does, for flags among IMREAD_UNCHANGED and
// combinations of IMREAD_COLOR, IMREAD_ANYDEPTH, IMREAD_ANYCOLOR and
// IMREAD_IGNORE_ORIENTATION (DecodePngHandles); palette, grey + alpha, transparency
// and 1-, 2- and 4-bit inputs are expanded as OpenCV does. Returns false (and leaves
// `image` empty) when OpenCV itself should decode the file: an eXIf chunk that imread
// may turn the image by. Throws InputError naming `name` on a corrupt or truncated file.
bool DecodePng(const unsigned char* data, size_t size, int flags, const std::string& name, cv::Mat* image);
bool DecodePngHandles(int flags);

// Encodes an 8-bit grey or BGR image as cv::imencode(".jpg", image, buf,
// {IMWRITE_JPEG_QUALITY, quality}) does (libjpeg's defaults: 4:2:0 chroma subsampling,
// baseline quantisation tables, no optimised Huffman tables, not progressive).
std::vector<unsigned char> EncodeJpeg(const cv::Mat& image, int quality);

// Decodes a JPEG as cv::imdecode(buf, IMREAD_COLOR) (color) or IMREAD_GRAYSCALE does:
// libjpeg's default (integer) DCT and colour conversion, CV_8UC3 BGR or CV_8UC1.
// CMYK files are refused. Throws InputError naming `name` on a corrupt or truncated file.
cv::Mat DecodeJpeg(const unsigned char* data, size_t size, bool color, const std::string& name);

}  // namespace stepover
