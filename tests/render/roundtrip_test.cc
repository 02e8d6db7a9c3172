// Round trips (issue 2): calib.yml read back by OpenCV gives the same K, P1, P2, Q;
// the EXR depth, PFM disparity and 16-bit mask PNGs read back equal what was written;
// calib.txt and truth.json carry the contract's keys.
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.h"
#include "core/image_io.h"
#include "render/stereo_pair.h"
#include "test_scenes.h"

namespace stepover::render {
namespace {
namespace roundtrip_test {

// Bitwise equality of two float images (inf included).
bool SameFloats(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  for (int y = 0; y < a.rows; ++y)
    if (std::memcmp(a.ptr(y), b.ptr(y), a.cols * a.elemSize()) != 0) return false;
  return true;
}

class RoundTrip : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    Scene s = testing::SmallScene("two_boxes", 0.5, 1);
    s.camera.pitch = 10.0;  // the horizon and the sky (inf depth) in view
    dir_ = testing::TestDir("roundtrip");
    RenderOptions opt;
    opt.progress = false;
    pair_ = new StereoPair(RenderStereoPair(s, opt));
    WriteStereoPair(dir_, *pair_);
  }
  static void TearDownTestSuite() { delete pair_; }
  static std::string dir_;
  static StereoPair* pair_;
};
std::string RoundTrip::dir_;
StereoPair* RoundTrip::pair_ = nullptr;

TEST_F(RoundTrip, CalibYmlThroughFileStorage) {
  cv::FileStorage fs(dir_ + "/calib.yml", cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  const StereoCalib& c = pair_->calib;
  auto same = [](const cv::Mat& m, const cv::Mat& ref, const char* what) {
    ASSERT_EQ(m.size(), ref.size()) << what;
    EXPECT_LE(cv::norm(m, ref, cv::NORM_INF), 1e-12 * std::max(1.0, cv::norm(ref, cv::NORM_INF))) << what;
  };
  cv::Mat K1, K2, P1, P2, Q, R, T, D1, fp;
  fs["K1"] >> K1, fs["K2"] >> K2, fs["P1"] >> P1, fs["P2"] >> P2, fs["Q"] >> Q, fs["R"] >> R, fs["T"] >> T;
  fs["D1"] >> D1, fs["floor_plane"] >> fp;
  same(K1, cv::Mat(c.K1), "K1");
  same(K2, cv::Mat(c.K2), "K2");
  same(P1, cv::Mat(c.P1), "P1");
  same(P2, cv::Mat(c.P2), "P2");
  same(Q, cv::Mat(c.Q), "Q");
  same(R, cv::Mat(cv::Matx33d::eye()), "R");
  EXPECT_NEAR(T.at<double>(0), -0.06, 1e-15);  // X_right = X_left - (B, 0, 0)
  EXPECT_EQ(cv::norm(D1), 0.0);
  EXPECT_EQ(static_cast<int>(fs["image_width"]), 320);
  EXPECT_EQ(static_cast<int>(fs["image_height"]), 240);
  EXPECT_NEAR(static_cast<double>(fs["camera_height"]), 0.40, 1e-15);
  ASSERT_EQ(fp.total(), 4u);
  // The floor plane: n unit, pointing up (towards the camera), d = camera height.
  EXPECT_NEAR(std::hypot(fp.at<double>(0), fp.at<double>(1), fp.at<double>(2)), 1.0, 1e-12);
  EXPECT_NEAR(fp.at<double>(3), 0.40, 1e-12);
  EXPECT_NEAR(fp.at<double>(1), -std::cos(Deg2Rad(10.0)), 1e-12);  // up is -y in a camera pitched 10 deg down
  // The Q matrix reprojects a disparity to the right depth: Z = f B / d.
  const cv::Vec4d X = cv::Matx44d(Q) * cv::Vec4d(100, 50, 20, 1);
  EXPECT_NEAR(X[2] / X[3], 300.0 * 0.06 / 20, 1e-12);
}

TEST_F(RoundTrip, DepthExrDisparityPfmMaskPng) {
  const cv::Mat dl = ReadExrDepth(dir_ + "/depth_left.exr"), dr = ReadExrDepth(dir_ + "/depth_right.exr");
  EXPECT_TRUE(SameFloats(dl, pair_->depth_left));
  EXPECT_TRUE(SameFloats(dr, pair_->depth_right));
  const cv::Mat d0 = ReadPfm(dir_ + "/disp0.pfm"), d1 = ReadPfm(dir_ + "/disp1.pfm");
  EXPECT_TRUE(SameFloats(d0, pair_->disp0));
  EXPECT_TRUE(SameFloats(d1, pair_->disp1));
  // The sky is in view: inf survives both formats.
  int inf = 0;
  for (int x = 0; x < d0.cols; ++x) inf += std::isinf(d0.at<float>(0, x)) && std::isinf(dl.at<float>(0, x));
  EXPECT_GT(inf, 0);
  for (const char* m : {"mask_left.png", "mask_right.png"}) {
    const cv::Mat mask = cv::imread(dir_ + "/" + m, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(mask.type(), CV_16UC1) << m;
    EXPECT_EQ(cv::norm(mask, std::string(m) == "mask_left.png" ? pair_->mask_left : pair_->mask_right, cv::NORM_INF), 0.0);
    double lo, hi;
    cv::minMaxLoc(mask, &lo, &hi);
    EXPECT_EQ(lo, 0);
    EXPECT_EQ(hi, 65535);  // sky
  }
  const cv::Mat occ = cv::imread(dir_ + "/occlusion_left.png", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(occ.type(), CV_8UC1);
  EXPECT_EQ(cv::norm(occ, pair_->occlusion_left, cv::NORM_INF), 0.0);
  const cv::Mat left = cv::imread(dir_ + "/left.png", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(left.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(left, pair_->left, cv::NORM_INF), 0.0);
}

TEST_F(RoundTrip, CalibTxtAndTruthJson) {
  std::istringstream txt(ReadFile(dir_ + "/calib.txt"));
  std::map<std::string, std::string> kv;
  for (std::string line; std::getline(txt, line);) {
    const auto eq = line.find('=');
    if (eq != std::string::npos) kv[line.substr(0, eq)] = line.substr(eq + 1);
  }
  for (const char* k : {"cam0", "cam1", "doffs", "baseline", "width", "height", "ndisp"}) EXPECT_TRUE(kv.count(k)) << k;
  EXPECT_DOUBLE_EQ(std::stod(kv["baseline"]), 60.0);  // mm
  const int ndisp = std::stoi(kv["ndisp"]);
  EXPECT_EQ(ndisp % 16, 0);
  double mx = 0;
  for (const cv::Mat* d : {&pair_->disp0, &pair_->disp1})
    for (int i = 0; i < static_cast<int>(d->total()); ++i)
      if (std::isfinite(d->at<float>(i))) mx = std::max(mx, static_cast<double>(d->at<float>(i)));
  EXPECT_GT(ndisp, mx);
  EXPECT_LE(ndisp, mx + 16);

  const nlohmann::json t = nlohmann::json::parse(ReadFile(dir_ + "/truth.json"));
  for (const char* k : {"scene", "boxes", "floor_plane_left", "camera_height", "decision"}) EXPECT_TRUE(t.contains(k)) << k;
  ASSERT_EQ(t["boxes"].size(), 2u);
  const auto& b = t["boxes"][1];  // 0.20 x 0.12 x 0.18, yaw 25
  EXPECT_DOUBLE_EQ(b["length"].get<double>(), 0.20);
  EXPECT_DOUBLE_EQ(b["width"].get<double>(), 0.12);
  EXPECT_DOUBLE_EQ(b["height"].get<double>(), 0.18);
  EXPECT_NEAR(b["extent_along_walk"].get<double>(), 0.20 * std::cos(Deg2Rad(25)) + 0.12 * std::sin(Deg2Rad(25)), 1e-12);
  ASSERT_EQ(b["corners_world"].size(), 8u);
  ASSERT_EQ(b["corners_left"].size(), 8u);
  // corners_left = the left camera's view of corners_world; top corners at the box height.
  EXPECT_NEAR(b["corners_world"][4][2].get<double>(), 0.18, 1e-15);
  const auto& fp = t["floor_plane_left"];
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d X(b["corners_left"][i][0], b["corners_left"][i][1], b["corners_left"][i][2]);
    const Eigen::Vector3d n(fp[0], fp[1], fp[2]);
    // The distance of each corner above the floor plane is its world Z.
    EXPECT_NEAR(n.dot(X) + fp[3].get<double>(), b["corners_world"][i][2].get<double>(), 1e-12);
  }
  // Decision for the nearest box (0.10 x 0.06 x 0.08, yaw 0): lift 0.10, stride 0.10 + 0.12 + 0.04.
  EXPECT_EQ(t["decision"]["crossable"], true);
  EXPECT_NEAR(t["decision"]["step_height"].get<double>(), 0.10, 1e-12);
  EXPECT_NEAR(t["decision"]["step_length"].get<double>(), 0.26, 1e-12);
}

TEST(TruthJson, NoBoxIsCrossable) {
  Scene s = testing::SmallScene("no_box", 0.25, 1);
  RenderOptions opt;
  opt.progress = false;
  const StereoPair p = RenderStereoPair(s, opt);
  EXPECT_TRUE(p.truth["boxes"].empty());
  EXPECT_EQ(p.truth["decision"]["crossable"], true);
  EXPECT_EQ(p.truth["decision"]["step_height"], 0.0);
  double lo, hi;
  cv::minMaxLoc(p.mask_left, &lo, &hi);
  EXPECT_EQ(hi, 0);  // floor everywhere
}

TEST(TruthJson, LargeBoxIsNotCrossable) {
  const StereoPair p = RenderStereoPair(testing::SmallScene("large_box_far", 0.25, 1), {false});
  EXPECT_EQ(p.truth["decision"]["crossable"], false);
  EXPECT_DOUBLE_EQ(p.truth["boxes"][0]["length"].get<double>(), 0.40);
}

}  // namespace roundtrip_test
}  // namespace
}  // namespace stepover::render
