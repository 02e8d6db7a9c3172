// stepover's own PNG and JPEG codecs (core/image_codecs.h) against OpenCV's imgcodecs,
// which they replace in the program: the same encoded bytes, the same decoded pixels and
// types for every imread flag and every kind of PNG (palette, grey + alpha,
// transparency, 1- to 16-bit, interlaced); corrupt and truncated files are InputErrors
// naming the file; other formats go through the module stepover-opencv.so.
#include <png.h>

#include <csetjmp>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/image_codecs.h"
#include "core/image_io.h"

namespace stepover {
namespace {
namespace image_codecs_test {
namespace fs = std::filesystem;

std::string Tmp(const std::string& name) {
  const char* t = std::getenv("STEPOVER_TEST_TMP");
  fs::path p = fs::path(t ? t : "/tmp") / "core_image_codecs";
  fs::create_directories(p);
  return (p / name).string();
}

bool Same(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  for (int y = 0; y < a.rows; ++y)
    if (std::memcmp(a.ptr(y), b.ptr(y), a.cols * a.elemSize()) != 0) return false;
  return true;
}

std::string Describe(const cv::Mat& m) {
  return std::to_string(m.cols) + "x" + std::to_string(m.rows) + " type " + std::to_string(m.type());
}

// Noise (hard for the codecs) over a smooth ramp (what renders look like).
cv::Mat TestImage(int w, int h, int type, unsigned seed) {
  cv::Mat m(h, w, type);
  std::mt19937 rng(seed);
  const int depth = CV_MAT_DEPTH(type), cn = CV_MAT_CN(type);
  const int top = depth == CV_16U ? 65535 : 255;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < cn; ++c) {
        const int ramp = (x * 7 + y * 3 + c * 50) * top / (7 * w + 3 * h + 150);
        const int v = std::clamp(ramp + static_cast<int>(rng() % 41) - 20, 0, top);
        if (depth == CV_16U) m.ptr<uint16_t>(y)[x * cn + c] = static_cast<uint16_t>(v);
        else m.ptr<uint8_t>(y)[x * cn + c] = static_cast<uint8_t>(v);
      }
  return m;
}

std::vector<unsigned char> Bytes(const std::string& path) {
  const std::string s = ReadFile(path);
  return std::vector<unsigned char>(s.begin(), s.end());
}

void WriteBytes(const std::string& path, const std::vector<unsigned char>& bytes) {
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), bytes.size());
}

// A PNG of any colour type and bit depth written with libpng itself (neither OpenCV nor
// stepover writes palettes, grey + alpha or low bit depths): random samples, a full
// palette, an optional tRNS chunk.
struct PngSpec {
  int color_type, bit_depth;
  bool trns = false, interlaced = false;
};

bool WritePngRaw(png_structp png, png_infop info, const PngSpec* spec, int w, int h, png_bytepp rows,
                 png_colorp palette, png_bytep trans, png_color_16p trans_color) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_IHDR(png, info, w, h, spec->bit_depth, spec->color_type,
               spec->interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  const int entries = 1 << std::min(spec->bit_depth, 8);
  if (spec->color_type == PNG_COLOR_TYPE_PALETTE) png_set_PLTE(png, info, palette, entries);
  if (spec->trns)
    png_set_tRNS(png, info, trans, spec->color_type == PNG_COLOR_TYPE_PALETTE ? entries / 2 : 0, trans_color);
  png_write_info(png, info);
  png_write_image(png, rows);
  png_write_end(png, info);
  return true;
}

void WriteSpecPng(const std::string& path, const PngSpec& spec, int w, int h, unsigned seed) {
  FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_TRUE(f);
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  png_init_io(png, f);
  const int channels = spec.color_type == PNG_COLOR_TYPE_RGB         ? 3
                       : spec.color_type == PNG_COLOR_TYPE_RGB_ALPHA  ? 4
                       : spec.color_type == PNG_COLOR_TYPE_GRAY_ALPHA ? 2
                                                                      : 1;
  const size_t row_bytes = (static_cast<size_t>(w) * channels * spec.bit_depth + 7) / 8;
  std::mt19937 rng(seed);
  std::vector<std::vector<png_byte>> data(h, std::vector<png_byte>(row_bytes));
  std::vector<png_bytep> rows(h);
  for (int y = 0; y < h; ++y) {
    for (auto& b : data[y]) b = static_cast<png_byte>(rng());
    rows[y] = data[y].data();
  }
  std::vector<png_color> palette(256);
  for (int i = 0; i < 256; ++i)
    palette[i] = {static_cast<png_byte>(i), static_cast<png_byte>(255 - i), static_cast<png_byte>(i * 7)};
  std::vector<png_byte> trans(256);
  for (int i = 0; i < 256; ++i) trans[i] = static_cast<png_byte>(i * 3);
  // The transparent colour: a sample value present in the data (the first pixel's).
  png_color_16 trans_color{};
  const int top = (1 << spec.bit_depth) - 1;
  trans_color.gray = static_cast<png_uint_16>(data[0][0] & top);
  trans_color.red = trans_color.green = trans_color.blue = static_cast<png_uint_16>(data[0][0] & top);
  const bool ok = WritePngRaw(png, info, &spec, w, h, rows.data(), palette.data(), trans.data(), &trans_color);
  png_destroy_write_struct(&png, &info);
  std::fclose(f);
  ASSERT_TRUE(ok);
}

// The imread flags stepover passes, and the rest of what DecodePng takes.
const int kFlags[] = {cv::IMREAD_UNCHANGED,
                      cv::IMREAD_GRAYSCALE,
                      cv::IMREAD_COLOR,
                      cv::IMREAD_ANYDEPTH,
                      cv::IMREAD_ANYDEPTH | cv::IMREAD_COLOR,
                      cv::IMREAD_ANYCOLOR,
                      cv::IMREAD_ANYCOLOR | cv::IMREAD_ANYDEPTH,
                      cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION};

TEST(ImageCodecsPng, RoundTripsEveryDepthAndChannelCount) {
  for (const int depth : {CV_8U, CV_16U})
    for (const int cn : {1, 3, 4}) {
      const cv::Mat img = TestImage(53, 29, CV_MAKETYPE(depth, cn), 7 + cn);
      std::vector<unsigned char> buf;
      ASSERT_TRUE(EncodePng(img, &buf));
      cv::Mat back;
      ASSERT_TRUE(DecodePng(buf.data(), buf.size(), cv::IMREAD_UNCHANGED, "mem.png", &back));
      EXPECT_TRUE(Same(img, back)) << Describe(img) << " came back " << Describe(back);
      // Through the files, and as OpenCV reads them.
      const std::string path = Tmp("rt_" + std::to_string(depth) + "_" + std::to_string(cn) + ".png");
      WriteImageAtomic(path, img);
      EXPECT_TRUE(Same(img, ReadImage(path))) << path;
      EXPECT_TRUE(Same(img, cv::imread(path, cv::IMREAD_UNCHANGED))) << path;
    }
}

TEST(ImageCodecsPng, EncodesTheBytesOpenCvEncodes) {
  for (const int depth : {CV_8U, CV_16U})
    for (const int cn : {1, 3, 4})
      for (const cv::Size size : {cv::Size(1, 1), cv::Size(64, 48), cv::Size(333, 101)}) {
        const cv::Mat img = TestImage(size.width, size.height, CV_MAKETYPE(depth, cn), 11 * cn + depth);
        std::vector<unsigned char> ours, theirs;
        ASSERT_TRUE(EncodePng(img, &ours));
        ASSERT_TRUE(cv::imencode(".png", img, theirs));
        EXPECT_EQ(ours, theirs) << Describe(img);
      }
  // A view into a larger image (rows not contiguous) encodes as its copy.
  const cv::Mat big = TestImage(80, 60, CV_8UC3, 3);
  const cv::Mat roi = big(cv::Rect(5, 7, 41, 33));
  std::vector<unsigned char> a, b;
  ASSERT_TRUE(EncodePng(roi, &a));
  ASSERT_TRUE(EncodePng(roi.clone(), &b));
  EXPECT_EQ(a, b);
  // Types PNG does not hold are left to OpenCV.
  std::vector<unsigned char> none;
  EXPECT_FALSE(EncodePng(cv::Mat(4, 4, CV_32FC1, cv::Scalar(1)), &none));
  EXPECT_FALSE(EncodePng(cv::Mat(4, 4, CV_8UC2, cv::Scalar(1)), &none));
  EXPECT_TRUE(none.empty());
}

TEST(ImageCodecsPng, DecodesEveryKindAsImreadDoes) {
  const PngSpec specs[] = {
      {PNG_COLOR_TYPE_GRAY, 1},         {PNG_COLOR_TYPE_GRAY, 2},         {PNG_COLOR_TYPE_GRAY, 4},
      {PNG_COLOR_TYPE_GRAY, 8},         {PNG_COLOR_TYPE_GRAY, 16},        {PNG_COLOR_TYPE_GRAY, 8, true},
      {PNG_COLOR_TYPE_GRAY, 16, true},  {PNG_COLOR_TYPE_GRAY, 2, true},   {PNG_COLOR_TYPE_RGB, 8},
      {PNG_COLOR_TYPE_RGB, 16},         {PNG_COLOR_TYPE_RGB, 8, true},    {PNG_COLOR_TYPE_RGB, 16, true},
      {PNG_COLOR_TYPE_PALETTE, 1},      {PNG_COLOR_TYPE_PALETTE, 2},      {PNG_COLOR_TYPE_PALETTE, 4},
      {PNG_COLOR_TYPE_PALETTE, 8},      {PNG_COLOR_TYPE_PALETTE, 8, true}, {PNG_COLOR_TYPE_PALETTE, 2, true},
      {PNG_COLOR_TYPE_GRAY_ALPHA, 8},   {PNG_COLOR_TYPE_GRAY_ALPHA, 16},  {PNG_COLOR_TYPE_RGB_ALPHA, 8},
      {PNG_COLOR_TYPE_RGB_ALPHA, 16},   {PNG_COLOR_TYPE_RGB, 8, false, true},
      {PNG_COLOR_TYPE_GRAY, 16, false, true}, {PNG_COLOR_TYPE_PALETTE, 4, false, true},
  };
  int n = 0;
  for (const PngSpec& spec : specs) {
    const std::string path = Tmp("kind_" + std::to_string(n) + ".png");
    WriteSpecPng(path, spec, 37, 19, 100 + n);
    ++n;
    for (const int flags : kFlags) {
      const cv::Mat theirs = cv::imread(path, flags);
      ASSERT_FALSE(theirs.empty()) << path;
      const cv::Mat ours = ReadImage(path, flags);
      EXPECT_TRUE(Same(ours, theirs)) << path << " (colour type " << spec.color_type << ", " << spec.bit_depth
                                      << "-bit" << (spec.trns ? ", tRNS" : "")
                                      << (spec.interlaced ? ", interlaced" : "") << ") flags " << flags << ": "
                                      << Describe(ours) << " vs OpenCV's " << Describe(theirs);
    }
  }
}

TEST(ImageCodecsPng, CorruptOrTruncatedFilesAreInputErrorsNamingTheFile) {
  const cv::Mat img = TestImage(64, 40, CV_8UC3, 5);
  std::vector<unsigned char> good;
  ASSERT_TRUE(EncodePng(img, &good));
  std::vector<std::pair<std::string, std::vector<unsigned char>>> bad;
  bad.emplace_back("header_only.png", std::vector<unsigned char>(good.begin(), good.begin() + 8));
  bad.emplace_back("half.png", std::vector<unsigned char>(good.begin(), good.begin() + good.size() / 2));
  bad.emplace_back("no_end.png", std::vector<unsigned char>(good.begin(), good.end() - 12));
  std::vector<unsigned char> flipped = good;
  flipped[good.size() / 2] ^= 0x5a;  // in the image data: a CRC (or zlib) error
  bad.emplace_back("flipped.png", flipped);
  std::vector<unsigned char> ihdr = good;
  ihdr[16] = 0xff;  // width's top byte: past libpng's limits, and the CRC no longer matches
  bad.emplace_back("ihdr.png", ihdr);
  for (const auto& [name, bytes] : bad) {
    const std::string path = Tmp(name);
    WriteBytes(path, bytes);
    try {
      ReadImage(path);
      ADD_FAILURE() << name << " was read";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
    cv::Mat out;
    EXPECT_THROW(DecodePng(bytes.data(), bytes.size(), cv::IMREAD_COLOR, name, &out), InputError) << name;
  }
  EXPECT_THROW(ReadImage(Tmp("missing.png")), InputError);
}

TEST(ImageCodecsJpeg, EncodesTheBytesAndDecodesThePixelsOpenCvDoes) {
  std::vector<cv::Mat> images = {TestImage(64, 48, CV_8UC3, 1), TestImage(37, 23, CV_8UC3, 2),
                                 TestImage(640, 16, CV_8UC3, 3), TestImage(31, 17, CV_8UC1, 4)};
  cv::Mat flat(24, 40, CV_8UC3, cv::Scalar(20, 120, 220));
  images.push_back(flat);
  const cv::Mat big = TestImage(90, 70, CV_8UC3, 6);
  images.push_back(big(cv::Rect(3, 5, 50, 41)));  // rows not contiguous
  for (const cv::Mat& img : images)
    for (const int q : {1, 10, 50, 75, 90, 95, 100}) {
      const std::vector<unsigned char> ours = EncodeJpeg(img, q);
      std::vector<unsigned char> theirs;
      ASSERT_TRUE(cv::imencode(".jpg", img, theirs, {cv::IMWRITE_JPEG_QUALITY, q}));
      EXPECT_EQ(ours, theirs) << Describe(img) << " quality " << q;
      EXPECT_TRUE(Same(DecodeJpeg(ours.data(), ours.size(), true, "mem.jpg"), cv::imdecode(theirs, cv::IMREAD_COLOR)))
          << Describe(img) << " quality " << q;
      EXPECT_TRUE(
          Same(DecodeJpeg(ours.data(), ours.size(), false, "mem.jpg"), cv::imdecode(theirs, cv::IMREAD_GRAYSCALE)))
          << Describe(img) << " quality " << q;
    }
}

TEST(ImageCodecsJpeg, CorruptOrTruncatedDataIsInputErrorNamingIt) {
  const std::vector<unsigned char> good = EncodeJpeg(TestImage(64, 48, CV_8UC3, 9), 90);
  const std::vector<unsigned char> header_only(good.begin(), good.begin() + 2);
  const std::vector<unsigned char> half(good.begin(), good.begin() + good.size() / 2);
  // A frame header (SOF0) whose sample precision is 3 bits: libjpeg refuses it.
  std::vector<unsigned char> garbage = good;
  for (size_t i = 0; i + 4 < garbage.size(); ++i)
    if (garbage[i] == 0xff && garbage[i + 1] == 0xc0) {
      garbage[i + 4] = 3;
      break;
    }
  const std::vector<unsigned char> not_jpeg = {'n', 'o', 't', ' ', 'j', 'p', 'e', 'g'};
  for (const std::vector<unsigned char>* bytes :
       std::initializer_list<const std::vector<unsigned char>*>{&header_only, &half, &garbage, &not_jpeg}) {
    try {
      DecodeJpeg(bytes->data(), bytes->size(), true, "broken.jpg");
      ADD_FAILURE() << bytes->size() << " bytes were decoded";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("broken.jpg"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(DecodeJpeg(nullptr, 0, true, "empty.jpg"), InputError);
}

// Formats stepover does not decode itself: OpenCV's imgcodecs, from stepover-opencv.so.
TEST(ImageCodecsFallback, OtherFormatsGoThroughOpenCv) {
  for (const std::string ext : {".bmp", ".tiff", ".ppm", ".jpg"}) {
    const cv::Mat img = TestImage(45, 27, CV_8UC3, 21);
    const std::string theirs_path = Tmp("opencv" + ext), ours_path = Tmp("ours" + ext);
    ASSERT_TRUE(cv::imwrite(theirs_path, img));
    for (const int flags : {cv::IMREAD_UNCHANGED, cv::IMREAD_COLOR, cv::IMREAD_GRAYSCALE})
      EXPECT_TRUE(Same(ReadImage(theirs_path, flags), cv::imread(theirs_path, flags))) << ext << " flags " << flags;
    WriteImageAtomic(ours_path, img);
    EXPECT_EQ(Bytes(ours_path), Bytes(theirs_path)) << ext;
  }
  // A float TIFF (no PNG holds it) through the writer.
  const cv::Mat f(5, 7, CV_32FC1, cv::Scalar(0.25));
  WriteImageAtomic(Tmp("float.tiff"), f);
  EXPECT_TRUE(Same(cv::imread(Tmp("float.tiff"), cv::IMREAD_UNCHANGED), f));
  // A file no codec reads is the usual InputError.
  WriteBytes(Tmp("junk.bmp"), {'B', 'M', 1, 2, 3});
  EXPECT_THROW(ReadImage(Tmp("junk.bmp")), InputError);
}

}  // namespace image_codecs_test
}  // namespace
}  // namespace stepover
