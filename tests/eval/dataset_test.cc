// Datasets: SHA-256 vectors, KITTI disparity PNG round trip, manifest, shards, and
// resume after an interruption (a truncated and a deleted file are redone, the
// complete scenes are skipped untouched).
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/image_io.h"
#include "core/progress.h"
#include "eval/dataset.h"
#include "eval/sha256.h"
#include "eval/sweep.h"

namespace stepover::eval {
namespace {
namespace dataset_test {
namespace fs = std::filesystem;

std::string TmpDir(const std::string& name) {
  const char* t = std::getenv("STEPOVER_TEST_TMP");
  fs::path p = fs::path(t ? t : "/tmp") / ("dataset_test_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  Sha256 h;  // a million 'a', fed in uneven pieces
  const std::string chunk(997, 'a');
  size_t left = 1000000;
  while (left) {
    const size_t n = std::min(left, chunk.size());
    h.Update(chunk.data(), n);
    left -= n;
  }
  EXPECT_EQ(h.HexDigest(), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

// The SHA-NI blocks and the portable ones agree, on every length around the block and
// padding boundaries and on large buffers fed whole (many blocks per call) or in pieces.
TEST(Sha256, HardwareAndPortableAgree) {
  std::mt19937 rng(11);
  std::string data(70000, '\0');
  for (auto& c : data) c = static_cast<char>(rng());
  auto digest = [&](bool hw, size_t n, size_t piece) {
    Sha256 h(hw);
    for (size_t at = 0; at < n; at += piece) h.Update(data.data() + at, std::min(piece, n - at));
    return h.HexDigest();
  };
  for (bool hw : {false, true}) {  // the known vectors both ways
    Sha256 a(hw);
    a.Update(std::string("abc"));
    EXPECT_EQ(a.HexDigest(), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad") << hw;
    Sha256 b(hw);
    b.Update(std::string(1000000, 'a'));
    EXPECT_EQ(b.HexDigest(), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0") << hw;
  }
  for (size_t n = 0; n <= 200; ++n) EXPECT_EQ(digest(true, n, n + 1), digest(false, n, n + 1)) << n;
  for (size_t piece : {1, 63, 64, 65, 4096, 70000})
    EXPECT_EQ(digest(true, data.size(), piece), digest(false, data.size(), piece)) << piece;
  if (!Sha256::HardwareAvailable()) GTEST_LOG_(INFO) << "no SHA-NI on this CPU: both digests were the portable code's";
}

TEST(Kitti, DisparityPngRoundTrip) {
  cv::Mat d(37, 53, CV_32FC1);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.2f, 250.0f);
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x) d.at<float>(y, x) = u(rng);
  d.at<float>(0, 0) = std::numeric_limits<float>::infinity();
  d.at<float>(1, 1) = std::nanf("");
  d.at<float>(2, 2) = -3.0f;
  d.at<float>(3, 3) = 0.0f;
  const std::string path = TmpDir("kitti") + "/000000_10.png";
  WriteImageAtomic(path, KittiDisparity(d));
  const cv::Mat png = ReadImage(path);
  ASSERT_EQ(png.type(), CV_16UC1);
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x) {
      const float v = d.at<float>(y, x);
      if (!std::isfinite(v) || v <= 0) {
        EXPECT_EQ(png.at<uint16_t>(y, x), 0) << y << "," << x;
      } else {
        EXPECT_EQ(png.at<uint16_t>(y, x), static_cast<uint16_t>(std::lround(v * 256.0)));
      }
    }
  const cv::Mat back = KittiDisparityToFloat(png);
  EXPECT_TRUE(std::isinf(back.at<float>(0, 0)));
  EXPECT_NEAR(back.at<float>(10, 10), d.at<float>(10, 10), 1.0 / 512 + 1e-6);
}

// A tiny sweep: 160x120 renders at spp 1.
std::string TinySweep(const std::string& dir, int yaws) {
  nlohmann::json base = nlohmann::json::parse(ReadFile(std::string(STEPOVER_SOURCE_DIR) + "/scenes/paper_box.json"));
  base["camera"]["width"] = 160, base["camera"]["height"] = 120;
  base["camera"]["fx"] = 150.0, base["camera"]["fy"] = 150.0;
  base["camera"]["cx"] = 79.5, base["camera"]["cy"] = 59.5;
  base["render"]["spp"] = 1;
  WriteFileAtomic(dir + "/tiny_base.json", base.dump(1));
  nlohmann::json yaw = nlohmann::json::array();
  for (int i = 0; i < yaws; ++i) yaw.push_back(10.0 * i);
  const nlohmann::json sweep = {{"name", "tiny"}, {"base", "tiny_base.json"}, {"grid", {{"boxes[0].yaw", yaw}}}};
  WriteFileAtomic(dir + "/tiny.json", sweep.dump(1));
  return dir + "/tiny.json";
}

TEST(Dataset, ManifestResumeAndKitti) {
  Progress::SetGloballyEnabled(false);
  const std::string dir = TmpDir("resume");
  const Sweep sweep = LoadSweep(TinySweep(dir, 3));
  DatasetOptions o;
  o.out_dir = dir + "/ds";
  o.kitti = true;
  o.progress = false;
  DatasetResult r = GenerateDataset(sweep, o);
  EXPECT_EQ(r.rendered, 3);
  EXPECT_EQ(r.skipped, 0);
  const nlohmann::json m = nlohmann::json::parse(ReadFile(o.out_dir + "/manifest.json"));
  EXPECT_EQ(m["complete"], 3);
  EXPECT_EQ(m["scenes"].size(), 3u);
  const auto& files = m["scenes"][1]["sha256"];
  EXPECT_EQ(files.size(), PairFiles().size() + 4);  // + the KITTI files
  EXPECT_EQ(files["tiny_1/left.png"], Sha256File(o.out_dir + "/tiny_1/left.png"));
  EXPECT_EQ(files["kitti/disp_occ_0/000001_10.png"], Sha256File(o.out_dir + "/kitti/disp_occ_0/000001_10.png"));
  // The KITTI disparity is the ground truth disparity x 256.
  const cv::Mat kd = ReadImage(o.out_dir + "/kitti/disp_occ_0/000001_10.png");
  const cv::Mat d0 = ReadPfm(o.out_dir + "/tiny_1/disp0.pfm");
  int checked = 0;
  for (int y = 0; y < d0.rows; y += 7)
    for (int x = 0; x < d0.cols; x += 7)
      if (std::isfinite(d0.at<float>(y, x)) && d0.at<float>(y, x) > 0) {
        EXPECT_EQ(kd.at<uint16_t>(y, x), std::lround(d0.at<float>(y, x) * 256.0));
        ++checked;
      }
  EXPECT_GT(checked, 100);

  // Interrupt: truncate a file of scene 1, delete one of scene 2; scene 0 untouched.
  const auto mtime0 = fs::last_write_time(o.out_dir + "/tiny_0/left.png");
  const std::string hash0 = Sha256File(o.out_dir + "/tiny_0/truth.json");
  fs::resize_file(o.out_dir + "/tiny_1/disp0.pfm", 100);
  fs::remove(o.out_dir + "/tiny_2/mask_left.png");
  EXPECT_TRUE(SceneComplete(o.out_dir, "tiny_0", 0, true));
  EXPECT_FALSE(SceneComplete(o.out_dir, "tiny_1", 1, true));
  EXPECT_FALSE(SceneComplete(o.out_dir, "tiny_2", 2, true));
  r = GenerateDataset(sweep, o);
  EXPECT_EQ(r.rendered, 2);
  EXPECT_EQ(r.redone, 2);
  EXPECT_EQ(r.skipped, 1);
  EXPECT_EQ(r.rendered_names, (std::vector<std::string>{"tiny_1", "tiny_2"}));
  EXPECT_EQ(fs::last_write_time(o.out_dir + "/tiny_0/left.png"), mtime0);
  EXPECT_EQ(Sha256File(o.out_dir + "/tiny_0/truth.json"), hash0);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(SceneComplete(o.out_dir, "tiny_" + std::to_string(i), i, true));
  // Renders are deterministic: the redone scene equals a fresh render.
  EXPECT_EQ(ReadPfm(o.out_dir + "/tiny_1/disp0.pfm").size(), d0.size());
  EXPECT_EQ(cv::norm(ReadPfm(o.out_dir + "/tiny_1/disp0.pfm") != d0, cv::NORM_L1), 0.0);

  // A third run does nothing.
  r = GenerateDataset(sweep, o);
  EXPECT_EQ(r.rendered, 0);
  EXPECT_EQ(r.skipped, 3);

  // Read back, a pair has its occlusion mask (the floor's dense-disparity figures leave the
  // hidden pixels out); one of another type is refused, naming the file.
  const render::StereoPair back = LoadPairFolder(o.out_dir + "/tiny_0");
  EXPECT_EQ(back.occlusion_left.type(), CV_8UC1);
  EXPECT_EQ(back.occlusion_left.size(), back.mask_left.size());
  EXPECT_GT(cv::countNonZero(back.occlusion_left), 0);
  WriteImageAtomic(o.out_dir + "/tiny_0/occlusion_left.png", cv::Mat(4, 4, CV_8UC3, cv::Scalar(0, 0, 0)));
  try {
    LoadPairFolder(o.out_dir + "/tiny_0");
    ADD_FAILURE() << "an occlusion mask of the wrong type was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("occlusion_left.png"), std::string::npos) << e.what();
  }
}

TEST(Dataset, ShardsTogetherFillTheDataset) {
  Progress::SetGloballyEnabled(false);
  const std::string dir = TmpDir("shards");
  const Sweep sweep = LoadSweep(TinySweep(dir, 5));
  DatasetOptions o;
  o.out_dir = dir + "/ds";
  o.progress = false;
  o.shard = Shard{1, 2, "--shard"};
  DatasetResult r = GenerateDataset(sweep, o);
  EXPECT_EQ(r.scenes_shard, 2);  // scenes 1 and 3
  EXPECT_EQ(r.rendered_names, (std::vector<std::string>{"tiny_1", "tiny_3"}));
  nlohmann::json m = nlohmann::json::parse(ReadFile(o.out_dir + "/manifest.json"));
  EXPECT_EQ(m["complete"], 2);
  EXPECT_EQ(m["missing"].size(), 3u);
  o.shard = Shard{0, 2, "--shard"};
  r = GenerateDataset(sweep, o);
  EXPECT_EQ(r.rendered, 3);
  m = nlohmann::json::parse(ReadFile(o.out_dir + "/manifest.json"));
  EXPECT_EQ(m["complete"], 5);
  EXPECT_TRUE(m["missing"].empty());
}

}  // namespace dataset_test
}  // namespace
}  // namespace stepover::eval
