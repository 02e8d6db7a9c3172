#include "core/image_io.h"

#include <cmath>
#include <cstring>
#include <sstream>
#include <vector>

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.h"
#include "core/error.h"

namespace stepover {

void WriteImageAtomic(const std::string& path, const cv::Mat& image) {
  const auto dot = path.rfind('.');
  const std::string ext = dot == std::string::npos ? std::string(".png") : path.substr(dot);
  std::vector<unsigned char> buf;
  if (!cv::imencode(ext, image, buf)) throw std::runtime_error("cannot encode image " + path);
  WriteFileAtomic(path, buf);
}

cv::Mat ReadImage(const std::string& path, int flags) {
  cv::Mat img = cv::imread(path, flags);
  if (img.empty()) throw InputError(path, "", "a readable image (PNG, JPEG, PPM, ...)");
  return img;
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
  int w = 0, h = 0;
  double scale = 0;
  in >> magic >> w >> h >> scale;
  if (!in || (magic != "Pf" && magic != "PF") || w <= 0 || h <= 0)
    throw InputError(path, "header", "a PFM header 'Pf W H SCALE'");
  in.get();  // the single whitespace after the scale
  const size_t offset = static_cast<size_t>(in.tellg());
  const int channels = magic == "PF" ? 3 : 1;
  const size_t need = static_cast<size_t>(w) * h * channels * sizeof(float);
  if (bytes.size() < offset + need) throw InputError(path, "data", std::to_string(need) + " bytes of float data");
  const bool big_endian = scale > 0;
  cv::Mat img(h, w, CV_32FC1);
  for (int y = 0; y < h; ++y) {
    const char* row = bytes.data() + offset + static_cast<size_t>(h - 1 - y) * w * channels * sizeof(float);
    float* dst = img.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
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
  WriteFileAtomicVia(path, [&](const std::string& tmp) {
    Imf::Header header(depth.cols, depth.rows);
    // "Y" (luminance) is a channel OpenCV's imread knows, so that imread(IMREAD_UNCHANGED)
    // returns the depth as one float channel; "Z" is the depth channel by name (the
    // contract's, what compositing tools read). Both hold the same values.
    header.channels().insert("Y", Imf::Channel(Imf::FLOAT));
    header.channels().insert("Z", Imf::Channel(Imf::FLOAT));
    header.compression() = Imf::ZIP_COMPRESSION;
    Imf::OutputFile file(tmp.c_str(), header);
    Imf::FrameBuffer fb;
    char* base = (char*)depth.ptr<float>(0);
    fb.insert("Y", Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * depth.cols));
    fb.insert("Z", Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * depth.cols));
    file.setFrameBuffer(fb);
    file.writePixels(depth.rows);
  });
}

cv::Mat ReadExrDepth(const std::string& path) {
  try {
    Imf::InputFile file(path.c_str());
    const Imath::Box2i dw = file.header().dataWindow();
    const int w = dw.max.x - dw.min.x + 1, h = dw.max.y - dw.min.y + 1;
    // "Z" by name; a file with only "Y" (depth as OpenCV writes it) is read from "Y".
    const char* channel = file.header().channels().findChannel("Z") ? "Z" : "Y";
    if (!file.header().channels().findChannel(channel))
      throw InputError(path, "Z", "a float channel named Z (or Y)");
    cv::Mat depth(h, w, CV_32FC1);
    Imf::FrameBuffer fb;
    char* base = (char*)depth.ptr<float>(0) - (dw.min.x + static_cast<ptrdiff_t>(dw.min.y) * w) * sizeof(float);
    fb.insert(channel, Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * w));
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
