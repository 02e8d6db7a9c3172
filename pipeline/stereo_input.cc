#include "pipeline/stereo_input.h"

#include <filesystem>
#include <utility>

#include <opencv2/imgcodecs.hpp>  // the IMREAD_* flags only: the codecs are core/image_io.h
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/image_io.h"
#include "core/rectify.h"

namespace stepover::pipeline {
namespace {

// Reads one image of the pair and brings it to CV_8UC3 BGR. 16-bit inputs are scaled
// by 1/257 (full range to full range); grey images are replicated to three channels.
cv::Mat LoadEye(const std::string& path, int* channels_out) {
  if (!std::filesystem::exists(path)) throw InputError(path, "", "an image file (PNG), but it does not exist");
  cv::Mat raw = TryReadImage(path, cv::IMREAD_UNCHANGED);
  if (raw.empty()) throw InputError(path, "", "a readable image (PNG 8- or 16-bit), but OpenCV cannot decode it");
  if (raw.depth() != CV_8U && raw.depth() != CV_16U)
    throw InputError(path, "", "an 8- or 16-bit image, got another pixel depth");
  const int ch = raw.channels();
  if (ch != 1 && ch != 3 && ch != 4) throw InputError(path, "", "1, 3 or 4 channels, got " + std::to_string(ch));
  *channels_out = ch;
  return ToBgr8(raw);
}

}  // namespace

cv::Mat ToBgr8(const cv::Mat& img) {
  STEPOVER_CHECK((img.depth() == CV_8U || img.depth() == CV_16U) &&
                 (img.channels() == 1 || img.channels() == 3 || img.channels() == 4));
  cv::Mat bgr;
  if (img.channels() == 1) cv::cvtColor(img, bgr, cv::COLOR_GRAY2BGR);
  else if (img.channels() == 4) cv::cvtColor(img, bgr, cv::COLOR_BGRA2BGR);
  else bgr = img;
  if (bgr.depth() == CV_16U) bgr.convertTo(bgr, CV_8U, 1.0 / 257.0);
  return bgr;
}

StereoInput MakeStereoInput(const cv::Mat& left, const cv::Mat& right, const StereoCalib& calib,
                            std::string dir) {
  StereoInput in;
  in.dir = std::move(dir);
  in.left = ToBgr8(left);
  in.right = ToBgr8(right);
  in.calib = calib;
  return in;
}

StereoInput LoadStereoInput(const std::string& dir) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dir)) throw InputError(dir, "", "a folder with left.png, right.png and calib.yml");
  const std::string lp = (fs::path(dir) / "left.png").string();
  const std::string rp = (fs::path(dir) / "right.png").string();
  const std::string cp = (fs::path(dir) / "calib.yml").string();
  StereoInput in;
  in.dir = dir;
  int cl = 0, cr = 0;
  cv::Mat left = LoadEye(lp, &cl);
  cv::Mat right = LoadEye(rp, &cr);
  if (left.size() != right.size())
    throw InputError(rp, "", "the size of left.png (" + std::to_string(left.cols) + "x" + std::to_string(left.rows) +
                                 "), got " + std::to_string(right.cols) + "x" + std::to_string(right.rows));
  if (cl != cr)
    throw InputError(rp, "", "the channel count of left.png (" + std::to_string(cl) + "), got " + std::to_string(cr));
  StereoCalib calib = ReadCalibYml(cp);
  if (calib.image_width != left.cols || calib.image_height != left.rows)
    throw InputError(cp, "image_width/image_height",
                     "the images' size " + std::to_string(left.cols) + "x" + std::to_string(left.rows) + ", got " +
                         std::to_string(calib.image_width) + "x" + std::to_string(calib.image_height));
  if (calib.IsRectified()) {
    in.left = left;
    in.right = right;
    in.calib = calib;
  } else {
    // Every stage works in the rectified frame (stereo_input.h).
    RectifiedPair r = Rectify(left, right, calib);
    in.left = r.left;
    in.right = r.right;
    in.calib = r.calib;
    in.rectified_here = true;
  }
  return in;
}

}  // namespace stepover::pipeline
