// Core file formats: PFM and EXR round trips (bit-exact, inf kept), calib.yml read
// back by plain cv::FileStorage, atomic writes leave no temporary behind.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "core/atomic_file.h"
#include "core/calib.h"
#include "core/error.h"
#include "core/image_io.h"
#include "tests/run_stepover.h"

namespace stepover {
namespace {
namespace io_test {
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

// A header whose W x H x 3 x 4 bytes wrap around 2^64 to 776: the size check must not
// wrap (it did: the rows were then read far past the file's bytes).
TEST(ImageIo, PfmHeaderWhoseSizeWrapsIsInputError) {
  WriteFileAtomic(Tmp("wrap.pfm"), "PF\n2139423913 718524582\n-1\n" + std::string(776, '\0'));
  try {
    ReadPfm(Tmp("wrap.pfm"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "data") << e.what();
  }
  WriteFileAtomic(Tmp("noeol.pfm"), std::string("Pf\n1 1\n-1"));  // no byte after the scale
  EXPECT_THROW(ReadPfm(Tmp("noeol.pfm")), InputError);
}

// A data window that claims more pixels than any depth map (60000 x 60000: 14 GB of
// floats, which were allocated before OpenEXR found the file short) is InputError
// before anything is allocated.
TEST(ImageIo, ExrHugeDataWindowIsInputError) {
  WriteExrDepth(Tmp("small.exr"), Ramp(4, 3));
  std::string bytes = ReadFile(Tmp("small.exr"));
  const std::string attr = std::string("dataWindow\0box2i\0", 17);
  const size_t at = bytes.find(attr);
  ASSERT_NE(at, std::string::npos);
  const int32_t window[4] = {0, 0, 59999, 59999};  // xmin, ymin, xmax, ymax
  std::memcpy(&bytes[at + attr.size() + 4], window, sizeof window);
  bytes += std::string(60000 / 16 * 8, '\0');  // room for its line offset table (ZIP: 16 lines a chunk)
  WriteFileAtomic(Tmp("huge.exr"), bytes);
  try {
    ReadExrDepth(Tmp("huge.exr"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "dataWindow") << e.what();
  }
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

// Values no rig can have: exit 2 naming the file, the key and the expectation.
TEST(Calib, ImpossibleValuesAreInputErrors) {
  struct Case {
    const char* what;
    std::function<void(StereoCalib&)> spoil;
    const char* key;
  };
  const Case cases[] = {
      {"negative camera height", [](StereoCalib& c) { c.camera_height = -0.4; }, "camera_height"},
      {"zero camera height", [](StereoCalib& c) { c.camera_height = 0.0; }, "camera_height"},
      {"NaN camera height", [](StereoCalib& c) { c.camera_height = NAN; }, "camera_height"},
      {"zero focal length", [](StereoCalib& c) { c.K1(0, 0) = 0; }, "K1"},
      {"K not normalised", [](StereoCalib& c) { c.K2(2, 2) = 2; }, "K2"},
      {"NaN in P1", [](StereoCalib& c) { c.P1(1, 2) = NAN; }, "P1"},
      {"infinite distortion", [](StereoCalib& c) { c.D1.at<double>(0, 1) = INFINITY; }, "D1"},
      {"zero baseline", [](StereoCalib& c) { c.T = cv::Vec3d(0, 0, 0); }, "T"},
      {"right camera on -x", [](StereoCalib& c) { c.P2(0, 3) = 36.0; }, "P2"},
      {"reflection, not a rotation", [](StereoCalib& c) { c.R(2, 2) = -1; }, "R"},
      {"scaled rotation", [](StereoCalib& c) { c.R1 = c.R1 * 1.01; }, "R1"},
      {"non-unit floor normal", [](StereoCalib& c) { c.floor_plane = cv::Vec4d(0, -0.5, -0.5, 0.4); }, "floor_plane"},
      {"camera below the floor", [](StereoCalib& c) { c.floor_plane = cv::Vec4d(0, 0.866, 0.5, -0.4); }, "floor_plane"},
  };
  for (const Case& k : cases) {
    StereoCalib c = MakeParallelRig(640, 480, 600, 600, 319.5, 239.5, 0.06);
    c.camera_height = 0.4;
    c.floor_plane = cv::Vec4d(0, -0.866, -0.5, 0.4);
    k.spoil(c);
    const std::string path = Tmp("bad_calib.yml");
    WriteCalibYml(path, c);
    try {
      ReadCalibYml(path);
      ADD_FAILURE() << k.what << ": read without error";
    } catch (const InputError& e) {
      EXPECT_EQ(e.key(), k.key) << k.what << ": " << e.what();
      EXPECT_EQ(std::string(e.what()).rfind(path + ": " + k.key + ": expected ", 0), 0u) << e.what();
    }
  }
}

// `measure` on a pair whose calib.yml has camera_height -0.4 exits 2 naming it (it used
// to measure and report "no obstacle").
TEST(Calib, MeasureExitsTwoOnAnImpossibleCalibration) {
  const std::string dir = Tmp("bad_rig");
  fs::create_directories(dir);
  const cv::Mat img(120, 160, CV_8UC3, cv::Scalar(90, 120, 150));
  WriteImageAtomic(dir + "/left.png", img);
  WriteImageAtomic(dir + "/right.png", img);
  StereoCalib c = MakeParallelRig(160, 120, 150, 150, 79.5, 59.5, 0.06);
  c.camera_height = -0.4;
  WriteCalibYml(dir + "/calib.yml", c);
  int rc = 0;
  const std::string out = test_util::RunStepover("measure " + dir, &rc, test_util::Stderr::kCapture);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_EQ(out.rfind("stepover: " + dir + "/calib.yml: camera_height: expected a positive height", 0), 0u) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
}

// A matrix header declaring 80 GB is refused before OpenCV allocates it (found by the
// calib_yml fuzzer: the process died out of memory).
TEST(Calib, HugeDeclaredMatrixIsInputError) {
  WriteFileAtomic(Tmp("huge.yml"), std::string("%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
                                               "K1: !!opencv-matrix\n   rows: 100000\n   cols: 100000\n   dt: d\n"
                                               "   data: [ 1. ]\n"));
  try {
    ReadCalibYml(Tmp("huge.yml"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "K1") << e.what();
  }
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

}  // namespace io_test
}  // namespace
}  // namespace stepover
