#include "render/sensor.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "render/random.h"

namespace stepover::render {
namespace {
constexpr uint64_t kSensorStream = 0x5e5e0;
}

double SrgbEncode(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
}

double SrgbDecode(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x <= 0.04045 ? x / 12.92 : std::pow((x + 0.055) / 1.055, 2.4);
}

double SensorNoiseVariance(const SensorSpec& s, double signal) {
  const double levels = std::ldexp(1.0, s.bit_depth) - 1.0;
  const double shot = s.full_well > 0 ? std::max(0.0, signal) / s.full_well : 0.0;
  const double read = s.read_sigma / levels;
  return shot + read * read;
}

cv::Mat ApplySensor(const cv::Mat& radiance, const SensorSpec& s, uint64_t seed, int eye, const SensorOptions& opt) {
  opt.Check();
  CV_Assert(radiance.type() == CV_32FC3);
  // Optical blur on the radiance (before anything saturates, as a lens would).
  cv::Mat lin = radiance;
  if (s.blur_sigma > 0) cv::GaussianBlur(radiance, lin, cv::Size(0, 0), s.blur_sigma, s.blur_sigma, cv::BORDER_REFLECT);
  const double gain = s.exposure * (eye == 1 ? s.right_gain : 1.0);
  const int bits = std::clamp(s.bit_depth, 1, 16);
  const double levels = std::ldexp(1.0, bits) - 1.0;
  const double read_sigma = s.read_sigma / levels;
  const bool srgb = s.gamma != "linear";
  cv::Mat out(lin.rows, lin.cols, opt.quantise ? (bits <= 8 ? CV_8UC3 : CV_16UC3) : CV_32FC3);
  // Gamma + quantisation in one step: code k covers the linear values whose encoded
  // value rounds to k, i.e. [decode((k - 0.5) / levels), decode((k + 0.5) / levels)),
  // so a binary search over these thresholds replaces a pow() per channel.
  std::vector<double> thresholds;
  if (opt.quantise && srgb) {
    thresholds.resize(static_cast<size_t>(levels));
    for (size_t k = 0; k < thresholds.size(); ++k) thresholds[k] = SrgbDecode((k + 0.5) / levels);
  }
  auto code = [&](double sig) -> int {
    if (!srgb) return static_cast<int>(std::lround(sig * levels));
    return static_cast<int>(std::upper_bound(thresholds.begin(), thresholds.end(), sig) - thresholds.begin());
  };
  tbb::parallel_for(tbb::blocked_range<int>(0, lin.rows, 4), [&](const tbb::blocked_range<int>& r) {
    for (int y = r.begin(); y != r.end(); ++y) {
      for (int x = 0; x < lin.cols; ++x) {
        const cv::Vec3f& L = lin.at<cv::Vec3f>(y, x);
        RandomStream rng(seed, kSensorStream + eye, x, y);
        double v[3], g[4] = {0, 0, 0, 0};
        // Shot and read noise are independent Gaussians, so their sum is one
        // Gaussian of the summed variance: one normal per channel (two Box-Muller
        // pairs per pixel), drawn whatever the settings so streams never shift.
        if (opt.noise) rng.Normal2(&g[0], &g[1]), rng.Normal2(&g[2], &g[3]);
        for (int c = 0; c < 3; ++c) {
          double sig = std::min(1.0, std::max(0.0, L[c] * gain));  // saturation at full well
          if (opt.noise) {
            const double shot_var = s.full_well > 0 ? sig / s.full_well : 0.0;
            sig += std::sqrt(shot_var + read_sigma * read_sigma) * g[c];
          }
          v[c] = std::clamp(sig, 0.0, 1.0);
        }
        if (!opt.quantise) {
          for (int c = 0; c < 3; ++c) v[c] = srgb ? SrgbEncode(v[c]) : v[c];
          out.at<cv::Vec3f>(y, x) = cv::Vec3f(float(v[0]), float(v[1]), float(v[2]));
        } else if (bits <= 8) {
          cv::Vec3b& o = out.at<cv::Vec3b>(y, x);
          for (int c = 0; c < 3; ++c) o[c] = static_cast<uint8_t>(code(v[c]));
        } else {
          cv::Vec3w& o = out.at<cv::Vec3w>(y, x);
          for (int c = 0; c < 3; ++c) o[c] = static_cast<uint16_t>(code(v[c]));
        }
      }
    }
  });
  if (!opt.quantise || s.jpeg_quality <= 0) return out;
  // JPEG round trip; libjpeg is 8-bit, so a deeper image goes through 8 bits and back.
  cv::Mat eight = out;
  if (bits != 8) out.convertTo(eight, CV_8UC3, 255.0 / levels);
  std::vector<unsigned char> buf;
  cv::imencode(".jpg", eight, buf, {cv::IMWRITE_JPEG_QUALITY, std::clamp(s.jpeg_quality, 1, 100)});
  cv::Mat decoded = cv::imdecode(buf, cv::IMREAD_COLOR);
  if (bits == 8) return decoded;
  cv::Mat back;
  decoded.convertTo(back, bits <= 8 ? CV_8UC3 : CV_16UC3, levels / 255.0);
  return back;
}

}  // namespace stepover::render
