// Sensor (issue 2): over a flat patch the mean and variance of (noisy - clean)
// match the noise model within 5 %; saturation, gain, gamma, quantisation, blur
// and JPEG behave as the contract's chain says.
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "render/sensor.h"

namespace stepover::render {
namespace {
namespace sensor_test {

cv::Mat Flat(double v, int size = 256) { return cv::Mat(size, size, CV_32FC3, cv::Scalar::all(v)); }

// Mean and variance of (a - b) over all channels, in units of full scale.
void DiffStats(const cv::Mat& a, const cv::Mat& b, double scale, double* mean, double* var) {
  cv::Mat fa, fb;
  a.convertTo(fa, CV_64FC3, 1.0 / scale);
  b.convertTo(fb, CV_64FC3, 1.0 / scale);
  const cv::Mat diff = fa - fb;
  const cv::Mat d = diff.reshape(1);
  cv::Scalar m, s;
  cv::meanStdDev(d, m, s);
  *mean = m[0];
  *var = s[0] * s[0];
}

TEST(Sensor, NoiseMatchesModelLinear16) {
  SensorSpec s;
  s.gamma = "linear";
  s.bit_depth = 16;
  s.full_well = 5000;
  s.read_sigma = 300;  // grey levels of 16 bits: 0.0046 of full scale
  const double signal = 0.3;
  SensorOptions clean;
  clean.noise = false;
  const cv::Mat noisy = ApplySensor(Flat(signal), s, 42, 0), ref = ApplySensor(Flat(signal), s, 42, 0, clean);
  ASSERT_EQ(noisy.type(), CV_16UC3);
  double mean, var;
  DiffStats(noisy, ref, 65535.0, &mean, &var);
  const double model = SensorNoiseVariance(s, signal);
  // Shot 0.3 / 5000 = 6.0e-5, read (300 / 65535)^2 = 2.1e-5; 16-bit quantisation adds 2e-11.
  EXPECT_NEAR(model, 0.3 / 5000 + std::pow(300.0 / 65535, 2), 1e-12);
  EXPECT_NEAR(var, model, 0.05 * model);
  EXPECT_LT(std::abs(mean), 0.05 * std::sqrt(model));
  std::printf("linear 16-bit: var %.4e vs model %.4e (%.2f %%), mean %.2e\n", var, model, 100 * (var / model - 1), mean);
}

TEST(Sensor, NoiseMatchesModelShotOnlyAndReadOnly) {
  for (int which = 0; which < 2; ++which) {
    SensorSpec s;
    s.gamma = "linear";
    s.bit_depth = 16;
    s.full_well = which == 0 ? 2000 : 0;
    s.read_sigma = which == 0 ? 0 : 500;
    SensorOptions unq;
    unq.quantise = false;
    SensorOptions clean = unq;
    clean.noise = false;
    const double signal = 0.6;
    double mean, var;
    DiffStats(ApplySensor(Flat(signal), s, 3, 1, unq), ApplySensor(Flat(signal), s, 3, 1, clean), 1.0, &mean, &var);
    const double model = SensorNoiseVariance(s, signal);
    EXPECT_NEAR(var, model, 0.05 * model) << (which == 0 ? "shot" : "read");
    EXPECT_LT(std::abs(mean), 0.05 * std::sqrt(model));
  }
}

TEST(Sensor, EightBitReadNoiseInGreyLevels) {
  // read_sigma is in grey levels of the output: 4 levels of 8 bits, linear gamma.
  SensorSpec s;
  s.gamma = "linear";
  s.bit_depth = 8;
  s.full_well = 0;
  s.read_sigma = 4.0;
  SensorOptions clean;
  clean.noise = false;
  double mean, var;
  // 0.4 * 255 = 102 exactly, so the clean value has no rounding offset.
  DiffStats(ApplySensor(Flat(0.4), s, 9, 0), ApplySensor(Flat(0.4), s, 9, 0, clean), 1.0, &mean, &var);
  // Rounding adds about 1/12 level^2 to the 16 level^2 of read noise.
  EXPECT_NEAR(var, 16.0 + 1.0 / 12, 0.05 * 16.0);
  EXPECT_LT(std::abs(mean), 0.05 * 4.0);
}

TEST(Sensor, EyesHaveIndependentStreams) {
  SensorSpec s;
  s.gamma = "linear";
  s.bit_depth = 16;
  SensorOptions unq;
  unq.quantise = false;
  const cv::Mat a = ApplySensor(Flat(0.4), s, 5, 0, unq), b = ApplySensor(Flat(0.4), s, 5, 1, unq);
  cv::Mat da = a.reshape(1) - 0.4, db = b.reshape(1) - 0.4;
  const double corr = da.dot(db) / std::sqrt(da.dot(da) * db.dot(db));
  EXPECT_LT(std::abs(corr), 0.02);
}

TEST(Sensor, ExposureSaturationGainGamma) {
  SensorSpec s;
  s.full_well = 0;
  s.read_sigma = 0;
  s.exposure = 2.0;
  s.right_gain = 0.5;
  // 0.3 * 2 = 0.6 -> sRGB 0.7977 -> 203; the right eye at gain 0.5: 0.3 -> 0.5838 -> 149.
  const cv::Mat l = ApplySensor(Flat(0.3, 8), s, 1, 0), r = ApplySensor(Flat(0.3, 8), s, 1, 1);
  ASSERT_EQ(l.type(), CV_8UC3);
  EXPECT_EQ(l.at<cv::Vec3b>(3, 3)[0], std::lround(SrgbEncode(0.6) * 255));
  EXPECT_EQ(l.at<cv::Vec3b>(3, 3)[0], 203);
  EXPECT_EQ(r.at<cv::Vec3b>(3, 3)[1], 149);
  // Saturation: anything above 1 after exposure is white.
  EXPECT_EQ(ApplySensor(Flat(0.9, 8), s, 1, 0).at<cv::Vec3b>(0, 0)[2], 255);
  // Linear gamma, 10 bits: 0.6 * 1023 = 613.8 -> 614.
  s.gamma = "linear";
  s.bit_depth = 10;
  const cv::Mat t = ApplySensor(Flat(0.3, 8), s, 1, 0);
  ASSERT_EQ(t.type(), CV_16UC3);
  EXPECT_EQ(t.at<cv::Vec3w>(2, 2)[0], 614);
  // sRGB round trip.
  for (double v : {0.0, 0.001, 0.02, 0.2, 0.7, 1.0}) EXPECT_NEAR(SrgbDecode(SrgbEncode(v)), v, 1e-12);
}

TEST(Sensor, BlurIsGaussianOnRadiance) {
  SensorSpec s;
  s.full_well = 0;
  s.read_sigma = 0;
  s.gamma = "linear";
  s.bit_depth = 16;
  s.blur_sigma = 2.0;
  SensorOptions unq;
  unq.quantise = false;
  // A single bright pixel spreads into a Gaussian of sigma 2 px: the neighbour at
  // distance 2 gets exp(-0.5) of the centre's value.
  cv::Mat img = Flat(0.0, 41);
  img.at<cv::Vec3f>(20, 20) = cv::Vec3f(0.5f, 0.5f, 0.5f);
  const cv::Mat out = ApplySensor(img, s, 1, 0, unq);
  const double c = out.at<cv::Vec3f>(20, 20)[0], n2 = out.at<cv::Vec3f>(20, 22)[0];
  EXPECT_NEAR(n2 / c, std::exp(-0.5), 0.01);
  EXPECT_NEAR(cv::sum(out)[0], 0.5, 1e-3);  // energy kept
}

TEST(Sensor, JpegChangesPixelsButNotTheMean) {
  SensorSpec s;
  s.jpeg_quality = 60;
  cv::Mat img(64, 64, CV_32FC3);
  cv::randu(img, 0.1, 0.6);
  s.read_sigma = 0;
  s.full_well = 0;
  const cv::Mat j = ApplySensor(img, s, 1, 0);
  s.jpeg_quality = 0;
  const cv::Mat p = ApplySensor(img, s, 1, 0);
  ASSERT_EQ(j.type(), CV_8UC3);
  EXPECT_GT(cv::norm(j, p, cv::NORM_L1), 0.0);  // lossy
  EXPECT_NEAR(cv::mean(j)[0], cv::mean(p)[0], 1.0);
}

}  // namespace sensor_test
}  // namespace
}  // namespace stepover::render
