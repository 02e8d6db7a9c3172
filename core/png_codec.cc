// PNG through libpng, mirroring OpenCV 4.6's PngDecoder / PngEncoder (core/image_codecs.h).
//
// libpng reports errors by longjmp to a setjmp point. Every setjmp here sits in a
// function that holds no object with a destructor and calls only libpng between the
// setjmp and its return, so that a longjmp never skips a C++ destructor; the C++ side
// (the image, the row pointers, the libpng structs' owner) lives in the callers.
#include <png.h>
#include <zlib.h>

#include <csetjmp>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>  // the IMREAD_* flags (header only)

#include "core/error.h"
#include "core/image_codecs.h"

namespace stepover {
namespace {

// The state libpng's callbacks see: plain C data.
struct PngIo {
  const unsigned char* data = nullptr;  // reading: the file
  size_t size = 0, pos = 0;
  unsigned char* out = nullptr;  // writing: malloc'ed, grown by doubling
  size_t out_size = 0, out_capacity = 0;
  char error[256] = {0};
};

void PngErrorFn(png_structp png, png_const_charp message) {
  auto* io = static_cast<PngIo*>(png_get_error_ptr(png));
  std::snprintf(io->error, sizeof io->error, "%s", message);
  png_longjmp(png, 1);
}

// Warnings (an sRGB profile libpng dislikes, ...) change nothing in the pixels.
void PngWarningFn(png_structp, png_const_charp) {}

void PngReadFn(png_structp png, png_bytep dst, png_size_t n) {
  auto* io = static_cast<PngIo*>(png_get_io_ptr(png));
  if (n > io->size - io->pos) png_error(png, "the file ends early (truncated)");
  std::memcpy(dst, io->data + io->pos, n);
  io->pos += n;
}

void PngWriteFn(png_structp png, png_bytep src, png_size_t n) {
  auto* io = static_cast<PngIo*>(png_get_io_ptr(png));
  if (n > io->out_capacity - io->out_size) {
    size_t capacity = io->out_capacity ? io->out_capacity : 65536;
    while (capacity - io->out_size < n) capacity *= 2;
    auto* grown = static_cast<unsigned char*>(std::realloc(io->out, capacity));
    if (!grown) png_error(png, "out of memory");
    io->out = grown;
    io->out_capacity = capacity;
  }
  std::memcpy(io->out + io->out_size, src, n);
  io->out_size += n;
}

void PngFlushFn(png_structp) {}

// Reads the chunks up to the image data.
bool PngReadInfo(png_structp png, png_infop info) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_info(png, info);
  return true;
}

// What the pixels are read into: `channels` 1, 3 or 4, `depth16` CV_16U (else CV_8U).
struct PngTarget {
  int channels;
  bool depth16;
  int color_type, bit_depth;  // the file's
  size_t row_bytes;           // expected after the transformations
  png_bytepp rows;
};

// OpenCV 4.6's PngDecoder::readData: the same transformations in the same order.
bool PngReadPixels(png_structp png, png_infop info, png_infop end, const PngTarget* t, PngIo* io) {
  if (setjmp(png_jmpbuf(png))) return false;
  const bool color = t->channels > 1;
  if (!t->depth16 && t->bit_depth == 16) png_set_strip_16(png);
  else png_set_swap(png);  // 16-bit samples are big-endian in the file (x86-64 is little-endian)
  if (t->channels < 4) png_set_strip_alpha(png);
  else png_set_tRNS_to_alpha(png);
  if (t->color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if ((t->color_type & PNG_COLOR_MASK_COLOR) == 0 && t->bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if ((t->color_type & PNG_COLOR_MASK_COLOR) && color) png_set_bgr(png);
  else if (color) png_set_gray_to_rgb(png);
  else png_set_rgb_to_gray(png, 1, 0.299, 0.587);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  // A file these transformations do not bring to the target's layout is refused rather
  // than read past the rows' ends.
  if (png_get_rowbytes(png, info) != t->row_bytes) {
    std::snprintf(io->error, sizeof io->error, "an unsupported sample layout (%d-bit, colour type %d)", t->bit_depth,
                  t->color_type);
    return false;
  }
  png_read_image(png, t->rows);
  png_read_end(png, end);
  return true;
}

// What is written: the file's IHDR, and the rows in OpenCV's order (BGR, little-endian).
struct PngSource {
  png_uint_32 width, height;
  int bit_depth, color_type;
  png_bytepp rows;
};

// OpenCV 4.6's PngEncoder::write with no parameters.
bool PngWriteImage(png_structp png, png_infop info, const PngSource* s, PngIo* io) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_write_fn(png, io, PngWriteFn, PngFlushFn);
  // OpenCV's "tune parameters for speed" when no compression level is given.
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
  png_set_compression_level(png, Z_BEST_SPEED);
  png_set_compression_strategy(png, Z_RLE);
  png_set_IHDR(png, info, s->width, s->height, s->bit_depth, s->color_type, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  png_set_bgr(png);
  png_set_swap(png);
  png_write_image(png, s->rows);
  png_write_end(png, info);
  return true;
}

// Owns a libpng read or write struct and its info structs.
struct PngReadStructs {
  png_structp png = nullptr;
  png_infop info = nullptr, end = nullptr;
  ~PngReadStructs() {
    if (png) png_destroy_read_struct(&png, info ? &info : nullptr, end ? &end : nullptr);
  }
};
struct PngWriteStructs {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~PngWriteStructs() {
    if (png) png_destroy_write_struct(&png, info ? &info : nullptr);
  }
};

}  // namespace

bool IsPng(const unsigned char* data, size_t size) { return size >= 8 && png_sig_cmp(data, 0, 8) == 0; }

bool DecodePngHandles(int flags) {
  const int known = cv::IMREAD_COLOR | cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR | cv::IMREAD_IGNORE_ORIENTATION;
  return flags == cv::IMREAD_UNCHANGED || (flags >= 0 && (flags & ~known) == 0);
}

bool DecodePng(const unsigned char* data, size_t size, int flags, const std::string& name, cv::Mat* image) {
  STEPOVER_CHECK(DecodePngHandles(flags));
  *image = cv::Mat();
  PngIo io;
  io.data = data;
  io.size = size;
  PngReadStructs s;
  s.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &io, PngErrorFn, PngWarningFn);
  if (s.png) s.info = png_create_info_struct(s.png);
  if (s.png) s.end = png_create_info_struct(s.png);
  if (!s.png || !s.info || !s.end) throw std::bad_alloc();
  png_set_read_fn(s.png, &io, PngReadFn);
  auto fail = [&](const std::string& why) { return InputError(name, "", "a readable PNG image (" + why + ")"); };
  if (!PngReadInfo(s.png, s.info)) throw fail(io.error);

  png_uint_32 width = 0, height = 0;
  int bit_depth = 0, color_type = 0;
  png_get_IHDR(s.png, s.info, &width, &height, &bit_depth, &color_type, nullptr, nullptr, nullptr);
  // imread may turn an image by its EXIF orientation: OpenCV decides those.
  if (flags != cv::IMREAD_UNCHANGED && !(flags & cv::IMREAD_IGNORE_ORIENTATION) &&
      png_get_valid(s.png, s.info, PNG_INFO_eXIf))
    return false;
  // OpenCV's limits (OPENCV_IO_MAX_IMAGE_WIDTH, _HEIGHT, _PIXELS defaults).
  if (width > (1u << 20) || height > (1u << 20) || uint64_t{width} * height > (uint64_t{1} << 30))
    throw fail("an image of at most 2^20 x 2^20 and 2^30 pixels, got " + std::to_string(width) + " x " +
               std::to_string(height));

  // The type PngDecoder::readHeader reports, then imread's choice for the flags.
  int channels = 1;
  if (color_type == PNG_COLOR_TYPE_RGB || color_type == PNG_COLOR_TYPE_PALETTE) {
    png_bytep trans = nullptr;
    int num_trans = 0;
    png_color_16p trans_values = nullptr;
    png_get_tRNS(s.png, s.info, &trans, &num_trans, &trans_values);
    channels = num_trans > 0 ? 4 : 3;
  } else if (color_type == PNG_COLOR_TYPE_GRAY_ALPHA || color_type == PNG_COLOR_TYPE_RGB_ALPHA) {
    channels = 4;
  }
  bool depth16 = bit_depth == 16;
  if (flags != cv::IMREAD_UNCHANGED) {
    if (!(flags & cv::IMREAD_ANYDEPTH)) depth16 = false;
    channels = (flags & cv::IMREAD_COLOR) || ((flags & cv::IMREAD_ANYCOLOR) && channels > 1) ? 3 : 1;
  }

  cv::Mat img(static_cast<int>(height), static_cast<int>(width), CV_MAKETYPE(depth16 ? CV_16U : CV_8U, channels));
  std::vector<png_bytep> rows(height);
  for (png_uint_32 y = 0; y < height; ++y) rows[y] = img.ptr<png_byte>(static_cast<int>(y));
  const PngTarget target{channels, depth16, color_type, bit_depth, img.cols * img.elemSize(), rows.data()};
  if (!PngReadPixels(s.png, s.info, s.end, &target, &io)) throw fail(io.error);
  *image = img;
  return true;
}

bool EncodePng(const cv::Mat& image, std::vector<unsigned char>* out) {
  const int depth = image.depth(), channels = image.channels();
  if ((depth != CV_8U && depth != CV_16U) || (channels != 1 && channels != 3 && channels != 4) || image.empty())
    return false;
  PngIo io;
  PngWriteStructs s;
  s.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &io, PngErrorFn, PngWarningFn);
  if (s.png) s.info = png_create_info_struct(s.png);
  if (!s.png || !s.info) throw std::bad_alloc();
  std::vector<png_bytep> rows(image.rows);
  for (int y = 0; y < image.rows; ++y) rows[y] = const_cast<png_bytep>(image.ptr<png_byte>(y));
  const PngSource source{static_cast<png_uint_32>(image.cols), static_cast<png_uint_32>(image.rows),
                         depth == CV_8U ? 8 : 16,
                         channels == 1   ? PNG_COLOR_TYPE_GRAY
                         : channels == 3 ? PNG_COLOR_TYPE_RGB
                                         : PNG_COLOR_TYPE_RGB_ALPHA,
                         rows.data()};
  const bool ok = PngWriteImage(s.png, s.info, &source, &io);
  if (ok) out->assign(io.out, io.out + io.out_size);
  std::free(io.out);
  if (!ok) throw std::runtime_error(std::string("cannot encode a PNG: ") + io.error);
  return true;
}

}  // namespace stepover
