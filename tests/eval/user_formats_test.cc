// Every output file read the way its users read it (issue 11), with OpenCV only and
// none of our readers: calib.yml through cv::FileStorage, depth_left.exr and the
// Middlebury PFM through cv::imread, the 16-bit masks through cv::imread, the KITTI
// disparity PNGs as the KITTI 2015 devkit reads them (d = v / 256, 0 = invalid). Each
// is checked against another file of the same folder (depth = f B / d, with f and B
// from calib.yml and d from disp0.pfm), so that a wrong writer shows as a disagreement.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.h"
#include "eval/dataset.h"
#include "eval/sweep.h"
#include "render/scene.h"
#include "render/stereo_pair.h"

namespace stepover::eval {
namespace {
namespace user_formats_test {
namespace fs = std::filesystem;

class UserFormats : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    render::Scene s = render::LoadScene(std::string(STEPOVER_SOURCE_DIR) + "/scenes/two_boxes.json");
    render::CameraSpec& c = s.camera;  // half size, same field of view
    c.width /= 2, c.height /= 2, c.fx *= 0.5, c.fy *= 0.5;
    c.cx = (c.cx + 0.5) * 0.5 - 0.5, c.cy = (c.cy + 0.5) * 0.5 - 0.5;
    c.pitch = 10.0;  // the sky (inf depth, mask 65535) in view
    s.render.spp = 1;
    s.prior = render::PriorSpec();  // calib.yml = the true rig, so f B / d is the depth
    const char* t = std::getenv("STEPOVER_TEST_TMP");
    dataset_ = (fs::path(t ? t : "/tmp") / "user_formats").string();
    fs::remove_all(dataset_);
    render::RenderOptions opt;
    opt.progress = false;
    const render::StereoPair pair = render::RenderStereoPair(s, opt);
    SweepItem item;
    item.index = 0;
    item.name = "scene";
    WriteScene(dataset_, item, pair, /*kitti=*/true);
    dir_ = dataset_ + "/scene/";
    cv::FileStorage fs(dir_ + "calib.yml", cv::FileStorage::READ);
    cv::Mat P2;
    fs["P2"] >> P2;
    fB_ = -P2.at<double>(0, 3);  // P2 = K [I | -B e_x]: P2(0,3) = -f B
    disp_ = cv::imread(dir_ + "disp0.pfm", cv::IMREAD_UNCHANGED);
  }
  static std::string dataset_, dir_;
  static double fB_;
  static cv::Mat disp_;
};
std::string UserFormats::dataset_, UserFormats::dir_;
double UserFormats::fB_ = 0;
cv::Mat UserFormats::disp_;

TEST_F(UserFormats, CalibYmlThroughFileStorage) {
  cv::FileStorage fs(dir_ + "calib.yml", cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat K1, P1, P2, Q, T;
  fs["K1"] >> K1, fs["P1"] >> P1, fs["P2"] >> P2, fs["Q"] >> Q, fs["T"] >> T;
  ASSERT_EQ(K1.size(), cv::Size(3, 3));
  ASSERT_EQ(P2.size(), cv::Size(4, 3));
  ASSERT_EQ(Q.size(), cv::Size(4, 4));
  EXPECT_EQ(static_cast<int>(fs["image_width"]), 320);
  EXPECT_EQ(static_cast<int>(fs["image_height"]), 240);
  // The scene's rig at half size: f = 300 px, B = 0.06 m (T = -B e_x).
  EXPECT_NEAR(K1.at<double>(0, 0), 300.0, 1e-9);
  EXPECT_NEAR(T.at<double>(0), -0.06, 1e-12);
  EXPECT_NEAR(fB_, 300.0 * 0.06, 1e-9);
  // cv::reprojectImageTo3D's convention: Q (x, y, d, 1) -> Z = f B / d.
  const cv::Vec4d X = cv::Matx44d(Q) * cv::Vec4d(100, 50, 12.5, 1);
  EXPECT_NEAR(X[2] / X[3], fB_ / 12.5, 1e-9);
}

TEST_F(UserFormats, MiddleburyPfmThroughImread) {
  ASSERT_FALSE(disp_.empty()) << "cv::imread could not read " << dir_ << "disp0.pfm";
  ASSERT_EQ(disp_.type(), CV_32FC1);
  ASSERT_EQ(disp_.size(), cv::Size(320, 240));
  // Top row first (PFM stores bottom to top): the sky at the top, the floor at the bottom.
  int sky_top = 0, floor_bottom = 0;
  for (int x = 0; x < disp_.cols; ++x) {
    sky_top += std::isinf(disp_.at<float>(0, x));
    floor_bottom += std::isfinite(disp_.at<float>(disp_.rows - 1, x)) && disp_.at<float>(disp_.rows - 1, x) > 0;
  }
  EXPECT_EQ(sky_top, disp_.cols);
  EXPECT_EQ(floor_bottom, disp_.cols);
  // The floor's disparity grows towards the bottom of the image (nearer).
  EXPECT_GT(disp_.at<float>(disp_.rows - 1, 160), disp_.at<float>(disp_.rows / 2 + 20, 160));
}

TEST_F(UserFormats, DepthExrThroughImreadIsFBOverD) {
  const cv::Mat depth = cv::imread(dir_ + "depth_left.exr", cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(depth.empty()) << "cv::imread could not read " << dir_ << "depth_left.exr";
  ASSERT_EQ(depth.type(), CV_32FC1);
  ASSERT_EQ(depth.size(), disp_.size());
  int finite = 0, inf = 0;
  double worst = 0;
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      const float z = depth.at<float>(y, x), d = disp_.at<float>(y, x);
      if (std::isinf(d)) {
        EXPECT_TRUE(std::isinf(z)) << y << "," << x;
        inf += std::isinf(z);
        continue;
      }
      ASSERT_TRUE(std::isfinite(z)) << y << "," << x;
      worst = std::max(worst, std::abs(z - fB_ / d) / z);
      ++finite;
    }
  EXPECT_GT(finite, depth.total() / 2);
  EXPECT_GT(inf, 0);
  EXPECT_LT(worst, 1e-6);  // float rounding only
  // The right view too: the same rig, the floor at the bottom row as far as in the left.
  const cv::Mat right = cv::imread(dir_ + "depth_right.exr", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(right.type(), CV_32FC1);
  EXPECT_NEAR(right.at<float>(right.rows - 1, 0), depth.at<float>(depth.rows - 1, 0), 1e-3);
}

TEST_F(UserFormats, SixteenBitMasksThroughImread) {
  const nlohmann::json truth = nlohmann::json::parse(ReadFile(dir_ + "truth.json"));
  const cv::Mat depth = cv::imread(dir_ + "depth_left.exr", cv::IMREAD_UNCHANGED);
  for (const char* name : {"mask_left.png", "mask_right.png"}) {
    const cv::Mat mask = cv::imread(dir_ + name, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(mask.type(), CV_16UC1) << name;
    std::vector<int> count(truth["boxes"].size() + 1, 0);
    int nothing = 0, other = 0;
    for (int i = 0; i < static_cast<int>(mask.total()); ++i) {
      const int v = mask.at<uint16_t>(i);
      if (v == 65535) {
        ++nothing;
      } else if (v < static_cast<int>(count.size())) {
        ++count[v];
      } else {
        ++other;
      }
      // Left: "nothing" exactly where the depth is inf.
      if (std::string(name) == "mask_left.png") {
        ASSERT_EQ(v == 65535, std::isinf(depth.at<float>(i))) << i;
      }
    }
    EXPECT_EQ(other, 0) << name;
    EXPECT_GT(nothing, 0) << name;
    EXPECT_GT(count[0], static_cast<int>(mask.total()) / 4) << name;  // the floor
    int boxes = 0;
    for (size_t k = 1; k < count.size(); ++k) boxes += count[k];
    EXPECT_GT(boxes, 500) << name;  // a box in view
  }
}

TEST_F(UserFormats, KittiPng16AsTheDevkitReadsIt) {
  const cv::Mat occ = cv::imread(dir_ + "occlusion_left.png", cv::IMREAD_UNCHANGED);
  for (const char* sub : {"disp_occ_0", "disp_noc_0"}) {
    const std::string path = dataset_ + "/kitti/" + sub + "/000000_10.png";
    const cv::Mat png = cv::imread(path, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(png.type(), CV_16UC1) << path;
    ASSERT_EQ(png.size(), disp_.size());
    const bool noc = std::string(sub) == "disp_noc_0";
    int valid = 0;
    for (int i = 0; i < static_cast<int>(png.total()); ++i) {
      const int v = png.at<uint16_t>(i);
      const float d = disp_.at<float>(i);
      const bool expect_valid = std::isfinite(d) && d > 0 && !(noc && occ.at<uint8_t>(i) != 0);
      ASSERT_EQ(v > 0, expect_valid) << sub << " pixel " << i;
      if (v == 0) continue;
      ++valid;
      ASSERT_LE(std::abs(v / 256.0 - d), 0.5 / 256 + 1e-6) << sub << " pixel " << i;  // devkit: d = v / 256
    }
    EXPECT_GT(valid, static_cast<int>(png.total()) / 2) << sub;
  }
  const cv::Mat left = cv::imread(dataset_ + "/kitti/image_2/000000_10.png", cv::IMREAD_UNCHANGED);
  EXPECT_EQ(left.size(), disp_.size());
  EXPECT_EQ(left.depth(), CV_8U);
}

}  // namespace user_formats_test
}  // namespace
}  // namespace stepover::eval
