// Core file formats: PFM and EXR round trips (bit-exact, inf kept), calib.yml read
// back by plain cv::FileStorage, atomic writes leave no temporary behind.
#include <cmath>
#include <filesystem>
#include <limits>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "core/atomic_file.h"
#include "core/calib.h"
#include "core/error.h"
#include "core/image_io.h"

namespace stepover {
namespace {
namespace fs = std::filesystem;

std::string Tmp(const std::string& name) {
  const char* t = std::getenv("STEPOVER_TEST_TMP");
  fs::path p = fs::path(t ? t : "/tmp") / "core_io";
  fs::create_directories(p);
  return (p / name).string();
}

cv::Mat Ramp(int w, int h) {
  cv::Mat m(h, w, CV_32FC1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) m.at<float>(y, x) = 0.001f * x + 0.37f * y + 1e-7f * x * y;
  m.at<float>(0, 0) = std::numeric_limits<float>::infinity();
  return m;
}

bool BitEqual(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() &&
         std::memcmp(a.data, b.data, a.total() * a.elemSize()) == 0;
}

TEST(ImageIo, PfmRoundTripIsBitExactAndBottomUp) {
  const cv::Mat m = Ramp(37, 11);
  WritePfm(Tmp("a.pfm"), m);
  const cv::Mat r = ReadPfm(Tmp("a.pfm"));
  EXPECT_TRUE(BitEqual(m, r));
  // Rows are stored bottom to top: the first data row is the image's last row.
  const std::string bytes = ReadFile(Tmp("a.pfm"));
  const size_t header = std::string("Pf\n37 11\n-1\n").size();
  float first;
  std::memcpy(&first, bytes.data() + header, 4);
  EXPECT_EQ(first, m.at<float>(10, 0));
}

TEST(ImageIo, ExrRoundTripIsBitExact) {
  const cv::Mat m = Ramp(64, 17);
  WriteExrDepth(Tmp("d.exr"), m);
  EXPECT_TRUE(BitEqual(m, ReadExrDepth(Tmp("d.exr"))));
}

TEST(ImageIo, BadFilesAreInputErrors) {
  WriteFileAtomic(Tmp("junk.pfm"), std::string("P5 nope"));
  EXPECT_THROW(ReadPfm(Tmp("junk.pfm")), InputError);
  EXPECT_THROW(ReadExrDepth(Tmp("junk.pfm")), InputError);
  EXPECT_THROW(ReadImage(Tmp("missing.png")), InputError);
}

TEST(AtomicFile, NoTemporaryLeftBehind) {
  const std::string dir = Tmp("atomic");
  fs::remove_all(dir);
  fs::create_directories(dir);
  WriteFileAtomic(dir + "/x.txt", std::string("hello"));
  WriteFileAtomic(dir + "/x.txt", std::string("world"));
  EXPECT_EQ(ReadFile(dir + "/x.txt"), "world");
  EXPECT_THROW(WriteFileAtomicVia(dir + "/y.txt", [](const std::string&) { throw std::runtime_error("boom"); }),
               std::runtime_error);
  int n = 0;
  for (auto& e : fs::directory_iterator(dir)) (void)e, ++n;
  EXPECT_EQ(n, 1);
}

TEST(Calib, YmlReadBackByFileStorage) {
  StereoCalib c = MakeParallelRig(640, 480, 600, 601, 319.5, 239.5, 0.06);
  c.camera_height = 0.4;
  c.floor_plane = cv::Vec4d(0, -0.866, -0.5, 0.4);
  WriteCalibYml(Tmp("calib.yml"), c);
  cv::FileStorage fs(Tmp("calib.yml"), cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat K1, P2, Q;
  fs["K1"] >> K1;
  fs["P2"] >> P2;
  fs["Q"] >> Q;
  EXPECT_DOUBLE_EQ(K1.at<double>(1, 1), 601);
  EXPECT_DOUBLE_EQ(P2.at<double>(0, 3), -600 * 0.06);
  EXPECT_DOUBLE_EQ(Q.at<double>(3, 2), 1 / 0.06);
  EXPECT_EQ(static_cast<int>(fs["image_width"]), 640);
  const StereoCalib r = ReadCalibYml(Tmp("calib.yml"));
  EXPECT_NEAR(r.baseline(), 0.06, 1e-15);
  EXPECT_TRUE(r.IsRectified());
  ASSERT_TRUE(r.floor_plane.has_value());
  EXPECT_DOUBLE_EQ((*r.floor_plane)[2], -0.5);
  EXPECT_DOUBLE_EQ(*r.camera_height, 0.4);
  // Q reprojects a disparity to the depth f B / d.
  const cv::Vec4d X = r.Q * cv::Vec4d(400, 300, 12.0, 1);
  EXPECT_NEAR(X[2] / X[3], 600 * 0.06 / 12.0, 1e-12);
}

TEST(Calib, MissingKeyNamesIt) {
  WriteFileAtomic(Tmp("partial.yml"), std::string("%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"));
  try {
    ReadCalibYml(Tmp("partial.yml"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "K1");
  }
}

}  // namespace
}  // namespace stepover
