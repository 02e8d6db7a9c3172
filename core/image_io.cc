#include "core/image_io.h"

#include <cctype>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <vector>

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfStdIO.h>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/image_codecs.h"
#include "core/module.h"
#include "core/opencv_io.h"

namespace stepover {

const OpencvIoApi& OpencvIo() {
  static const OpencvIoApi& api = ModuleApi<OpencvIoApi>("stepover-opencv.so", "stepover_opencv_io_api");
  return api;
}

void WriteImageAtomic(const std::string& path, const cv::Mat& image) {
  const auto dot = path.rfind('.');
  const std::string ext = dot == std::string::npos ? std::string(".png") : path.substr(dot);
  std::string lower = ext;
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  std::vector<unsigned char> buf;
  // PNG of the types it holds (all stepover writes) here; anything else as OpenCV encodes it.
  if (!(lower == ".png" && EncodePng(image, &buf)) && !OpencvIo().imencode(ext, image, &buf))
    throw std::runtime_error("cannot encode image " + path);
  WriteFileAtomic(path, buf);
}

cv::Mat ReadImage(const std::string& path, int flags) {
  const auto unreadable = [&](const std::string& why) {
    return InputError(path, "", "a readable image (PNG, JPEG, PPM, ...)" + why);
  };
  std::ifstream in(path, std::ios::binary);
  if (!in) throw unreadable("");
  // PNG (by its signature, as imread tells formats apart) here; anything else by OpenCV.
  unsigned char signature[8] = {0};
  in.read(reinterpret_cast<char*>(signature), sizeof signature);
  if (in.gcount() == sizeof signature && IsPng(signature, sizeof signature) && DecodePngHandles(flags)) {
    in.seekg(0);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    cv::Mat img;
    if (DecodePng(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), flags, path, &img)) return img;
  }
  in.close();
  cv::Mat img;
  try {
    img = OpencvIo().imread(path, flags);
  } catch (const cv::Exception& e) {
    // A header OpenCV refuses by throwing (a size past OPENCV_IO_MAX_IMAGE_PIXELS, ...).
    throw unreadable(": " + e.err);
  }
  if (img.empty()) throw unreadable("");
  return img;
}

cv::Mat TryReadImage(const std::string& path, int flags) {
  try {
    return ReadImage(path, flags);
  } catch (const InputError&) {
    return cv::Mat();
  }
}

void WritePfm(const std::string& path, const cv::Mat& image) {
  CV_Assert(image.type() == CV_32FC1);
  std::ostringstream out;
  out << "Pf\n" << image.cols << " " << image.rows << "\n-1\n";
  std::string bytes = out.str();
  const size_t header = bytes.size();
  const size_t row_bytes = static_cast<size_t>(image.cols) * sizeof(float);
  bytes.resize(header + row_bytes * image.rows);
  for (int y = 0; y < image.rows; ++y)  // bottom row first
    std::memcpy(&bytes[header + row_bytes * (image.rows - 1 - y)], image.ptr<float>(y), row_bytes);
  WriteFileAtomic(path, bytes);
}

cv::Mat ReadPfm(const std::string& path) {
  const std::string bytes = ReadFile(path);
  std::istringstream in(bytes);
  std::string magic;
  long w = 0, h = 0;
  double scale = 0;
  in >> magic >> w >> h >> scale;
  if (!in || (magic != "Pf" && magic != "PF") || w <= 0 || h <= 0 || w > INT_MAX || h > INT_MAX)
    throw InputError(path, "header", "a PFM header 'Pf W H SCALE' (W, H positive integers)");
  // The single whitespace after the scale, then the data.
  if (!std::isspace(static_cast<unsigned char>(in.get())) || in.tellg() < 0)
    throw InputError(path, "header", "a PFM header 'Pf W H SCALE' followed by a newline and the float data");
  const size_t offset = static_cast<size_t>(in.tellg());
  const size_t channels = magic == "PF" ? 3 : 1;
  // W * H * channels * 4 bytes, compared without overflow: a huge header must not wrap.
  const size_t row_bytes = static_cast<size_t>(w) * channels * sizeof(float);
  const size_t have = bytes.size() - offset;
  if (static_cast<size_t>(h) > have / row_bytes)
    throw InputError(path, "data", std::to_string(w) + " x " + std::to_string(h) + " x " + std::to_string(channels) +
                                       " floats after the header, got " + std::to_string(have) + " bytes");
  const bool big_endian = scale > 0;
  cv::Mat img(static_cast<int>(h), static_cast<int>(w), CV_32FC1);
  for (int y = 0; y < img.rows; ++y) {
    const char* row = bytes.data() + offset + static_cast<size_t>(img.rows - 1 - y) * row_bytes;
    float* dst = img.ptr<float>(y);
    for (int x = 0; x < img.cols; ++x) {
      uint32_t u;
      std::memcpy(&u, row + static_cast<size_t>(x) * channels * sizeof(float), 4);
      if (big_endian) u = __builtin_bswap32(u);
      std::memcpy(&dst[x], &u, 4);
    }
  }
  return img;
}

void WriteExrDepth(const std::string& path, const cv::Mat& depth) {
  CV_Assert(depth.type() == CV_32FC1 && depth.isContinuous());
  // Encoded in memory, then written atomically (WriteFileAtomic reports every failure).
  Imf::StdOSStream stream;
  {
    Imf::Header header(depth.cols, depth.rows);
    // "Y" (luminance) is a channel OpenCV's imread knows, so that imread(IMREAD_UNCHANGED)
    // returns the depth as one float channel; "Z" is the depth channel by name (the
    // contract's, what compositing tools read). Both hold the same values.
    header.channels().insert("Y", Imf::Channel(Imf::FLOAT));
    header.channels().insert("Z", Imf::Channel(Imf::FLOAT));
    header.compression() = Imf::ZIP_COMPRESSION;
    // zlib level 1: at 640x480 it encodes in 4 ms, not OpenEXR's default 4's 10 ms, for
    // a file 20 % larger (52 kB, not 43 kB); the pixels are the same, lossless either way.
    header.zipCompressionLevel() = 1;
    Imf::OutputFile file(stream, header);
    Imf::FrameBuffer fb;
    char* base = (char*)depth.ptr<float>(0);
    fb.insert("Y", Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * depth.cols));
    fb.insert("Z", Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * depth.cols));
    file.setFrameBuffer(fb);
    file.writePixels(depth.rows);
  }  // the file is complete when OutputFile is destroyed (it writes the offset table)
  WriteFileAtomic(path, stream.str());
}

cv::Mat ReadExrDepth(const std::string& path) {
  try {
    Imf::InputFile file(path.c_str());
    const Imath::Box2i dw = file.header().dataWindow();
    // In 64 bits: the corners are any ints. At most 2^28 pixels (a 1 GiB float map).
    const int64_t w = int64_t{dw.max.x} - dw.min.x + 1, h = int64_t{dw.max.y} - dw.min.y + 1;
    if (w < 1 || h < 1 || w > 65536 || h > 65536 || w * h > (int64_t{1} << 28))
      throw InputError(path, "dataWindow",
                       "a data window of 1..65536 x 1..65536 pixels, at most 2^28 in all, got " + std::to_string(w) +
                           " x " + std::to_string(h));
    // "Z" by name; a file with only "Y" (depth as OpenCV writes it) is read from "Y".
    const char* channel = file.header().channels().findChannel("Z") ? "Z" : "Y";
    if (!file.header().channels().findChannel(channel)) throw InputError(path, "Z", "a float channel named Z (or Y)");
    // Every chunk in the file (the offset table says so) before the map is allocated.
    if (!file.isComplete()) throw InputError(path, "", "a complete OpenEXR file (chunks are missing: truncated?)");
    cv::Mat depth(static_cast<int>(h), static_cast<int>(w), CV_32FC1);
    Imf::FrameBuffer fb;
    // Slice::Make offsets the buffer by the data window's origin itself.
    fb.insert(channel, Imf::Slice::Make(Imf::FLOAT, depth.ptr<float>(0), dw, sizeof(float), sizeof(float) * w));
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
    return depth;
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path, "", std::string("a readable OpenEXR file (") + e.what() + ")");
  }
}

}  // namespace stepover
