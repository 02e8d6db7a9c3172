// Determinism (issue 2): 1 and 2 threads give identical bytes for every output file.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/threads.h"
#include "render/stereo_pair.h"
#include "test_scenes.h"

namespace stepover::render {
namespace {
namespace determinism_test {

const char* kFiles[] = {"left.png",      "right.png",     "calib.yml",      "calib.txt",
                        "depth_left.exr", "depth_right.exr", "disp0.pfm",     "disp1.pfm",
                        "mask_left.png", "mask_right.png", "occlusion_left.png", "truth.json"};

void RenderWith(const Scene& s, int threads, const std::string& dir) {
  std::filesystem::remove_all(dir);
  ThreadLimit limit(threads);
  ASSERT_EQ(CurrentThreadCount(), threads);
  RenderOptions opt;
  opt.progress = false;
  WriteStereoPair(dir, RenderStereoPair(s, opt));
}

void CheckSameBytes(const Scene& s, const std::string& name) {
  const std::string a = testing::TestDir("determinism_" + name + "_1"), b = testing::TestDir("determinism_" + name + "_2");
  RenderWith(s, 1, a);
  RenderWith(s, 2, b);
  for (const char* f : kFiles) {
    const std::string fa = ReadFile(a + "/" + f), fb = ReadFile(b + "/" + f);
    EXPECT_GT(fa.size(), 0u) << f;
    EXPECT_TRUE(fa == fb) << name << ": " << f << " differs between 1 and 2 threads";
  }
}

TEST(Determinism, PaperBoxSoftShadowsNoise) {
  // Every random path: jittered samples, sun-disc shadow rays, sensor noise, blur.
  Scene s = testing::SmallScene("paper_box", 0.5, 4);
  s.sensor.blur_sigma = 0.7;
  s.render.tile = 8;  // many tiles, so that two threads interleave
  CheckSameBytes(s, "paper_box");
}

TEST(Determinism, JpegSixteenBit) {
  Scene s = testing::SmallScene("two_boxes", 0.25, 2);
  s.sensor.bit_depth = 12;
  s.sensor.jpeg_quality = 80;
  CheckSameBytes(s, "jpeg16");
}

TEST(Determinism, SeedChangesTheImage) {
  // The seed must matter (else "deterministic" would be vacuous).
  Scene s = testing::SmallScene("paper_box", 0.25, 2);
  RenderOptions opt;
  opt.progress = false;
  const StereoPair a = RenderStereoPair(s, opt);
  s.seed += 1;
  const StereoPair b = RenderStereoPair(s, opt);
  EXPECT_GT(cv::norm(a.left, b.left, cv::NORM_L1), 0.0);
  // ... but not the ground truth, which comes from pixel centres.
  EXPECT_EQ(cv::norm(a.depth_left, b.depth_left, cv::NORM_INF), 0.0);
}

}  // namespace determinism_test
}  // namespace
}  // namespace stepover::render
