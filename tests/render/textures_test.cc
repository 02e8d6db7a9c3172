// Procedural and image textures: ranges, periods in metres, determinism by seed,
// the image texture's RGB lookup, tiling and its path through the scene file.
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.h"
#include "render/random.h"
#include "render/sensor.h"
#include "render/stereo_pair.h"
#include "render/textures.h"
#include "test_scenes.h"

namespace stepover::render {
namespace {
namespace textures_test {

struct Stats {
  double mean = 0, var = 0, lo = 1e9, hi = -1e9;
};
template <typename F>
Stats Sample(F f, int n = 200, double extent = 7.3) {
  Stats s;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double v = f(extent * i / n + 0.0123, extent * j / n + 0.0456);
      sum += v, sum2 += v * v, s.lo = std::min(s.lo, v), s.hi = std::max(s.hi, v);
    }
  s.mean = sum / (n * n);
  s.var = sum2 / (n * n) - s.mean * s.mean;
  return s;
}

TEST(Textures, PatternsInUnitRangeWithContrast) {
  const uint64_t seed = 17;
  const Stats noise = Sample([&](double u, double v) { return NoisePattern(seed, u, v); });
  const Stats tiles = Sample([&](double u, double v) { return TilesPattern(seed, u, v); });
  const Stats wood = Sample([&](double u, double v) { return WoodPattern(seed, u, v); });
  const Stats check = Sample([](double u, double v) { return CheckerPattern(u, v); });
  for (const Stats* s : {&noise, &tiles, &wood, &check}) {
    EXPECT_GE(s->lo, 0.0);
    EXPECT_LE(s->hi, 1.0);
    EXPECT_GT(s->var, 1e-3);  // not flat
  }
  EXPECT_NEAR(noise.mean, 0.5, 0.1);
  EXPECT_NEAR(check.mean, 0.5, 0.02);
  EXPECT_DOUBLE_EQ(check.var, check.mean * (1 - check.mean));  // only 0 and 1
}

TEST(Textures, CheckerAndTilesPeriodInMetres) {
  Texture t;
  t.type = Texture::Type::kChecker;
  t.scale = 0.2;
  t.contrast = 1.0;
  // One period = two squares: 0.1 m squares alternate, 0.2 m repeats.
  EXPECT_NE(EvaluateTexture(t, 1, 0.05, 0.05)[0], EvaluateTexture(t, 1, 0.15, 0.05)[0]);
  EXPECT_EQ(EvaluateTexture(t, 1, 0.05, 0.05)[0], EvaluateTexture(t, 1, 0.25, 0.05)[0]);
  EXPECT_EQ(EvaluateTexture(t, 1, 0.05, 0.05)[0], EvaluateTexture(t, 1, 0.05 - 0.4, 0.05 + 0.6)[0]);
  // Contrast c: the factor spans 1 - c/2 .. 1 + c/2.
  t.contrast = 0.4;
  const double a = EvaluateTexture(t, 1, 0.05, 0.05)[0], b = EvaluateTexture(t, 1, 0.15, 0.05)[0];
  EXPECT_NEAR(std::max(a, b), 1.2, 1e-12);
  EXPECT_NEAR(std::min(a, b), 0.8, 1e-12);
  // Tiles: grout (dark) at multiples of the period, tile inside; about 8 % grout.
  EXPECT_LT(TilesPattern(3, 1.001, 0.5), 0.2);
  EXPECT_GT(TilesPattern(3, 1.5, 0.5), 0.6);
  const Stats grout = Sample([](double u, double v) { return TilesPattern(3, u, v) < 0.2 ? 1.0 : 0.0; }, 400);
  EXPECT_NEAR(grout.mean, 1 - 0.96 * 0.96, 0.01);
}

// Perlin gradient noise as textures.cc defined it with a table of the 16 directions'
// components, in float: the renderer's table-free version must give the same floats, bit
// for bit (the images of every scene depend on them).
float TableGradientNoise(uint64_t seed64, float x, float y) {
  static const float kGradX[16] = {1.0f,  0.92388f,  0.70711f,  0.38268f,  0.0f, -0.38268f, -0.70711f, -0.92388f,
                                   -1.0f, -0.92388f, -0.70711f, -0.38268f, 0.0f, 0.38268f,  0.70711f,  0.92388f};
  static const float kGradY[16] = {0.0f, 0.38268f,  0.70711f,  0.92388f,  1.0f,  0.92388f,  0.70711f,  0.38268f,
                                   0.0f, -0.38268f, -0.70711f, -0.92388f, -1.0f, -0.92388f, -0.70711f, -0.38268f};
  const uint32_t seed = static_cast<uint32_t>(seed64 ^ (seed64 >> 32));
  auto lattice = [&](int32_t i, int32_t j) {
    return Hash32(seed ^ (static_cast<uint32_t>(i) * 0x8da6b343u) ^ (static_cast<uint32_t>(j) * 0xd8163841u));
  };
  auto grad = [&](uint32_t h, float dx, float dy) { return kGradX[h >> 28] * dx + kGradY[h >> 28] * dy; };
  auto fade = [](float t) { return t * t * t * (t * (t * 6 - 15) + 10); };
  auto lerp = [](float a, float b, float t) { return a + (b - a) * t; };
  const float fx = std::floor(x), fy = std::floor(y);
  const int32_t i = static_cast<int32_t>(fx), j = static_cast<int32_t>(fy);
  const float rx = x - fx, ry = y - fy;
  const float n00 = grad(lattice(i, j), rx, ry), n10 = grad(lattice(i + 1, j), rx - 1, ry);
  const float n01 = grad(lattice(i, j + 1), rx, ry - 1), n11 = grad(lattice(i + 1, j + 1), rx - 1, ry - 1);
  const float tx = fade(rx), ty = fade(ry);
  return 1.41421356f * lerp(lerp(n00, n10, tx), lerp(n01, n11, tx), ty);
}

TEST(Textures, GradientNoiseIsThePerlinTableVersionBitForBit) {
  int differ = 0;
  for (uint64_t seed : {uint64_t{0}, uint64_t{17}, uint64_t{0xfedcba9876543210ull}})
    for (int i = 0; i < 300; ++i)
      for (int j = 0; j < 300; ++j) {
        // Both signs, lattice points included (i, j multiples of 20).
        const float x = -7.5f + 0.05f * i, y = -7.5f + 0.05f * j;
        const float want = TableGradientNoise(seed, x, y);
        const float got = static_cast<float>(GradientNoise(seed, x, y));
        if (std::memcmp(&want, &got, sizeof want) != 0) ++differ;
      }
  EXPECT_EQ(differ, 0);
  // The directions are not all one: the noise varies (a constant table would pass above
  // only if the reference were wrong too).
  EXPECT_NE(GradientNoise(17, 0.3, 0.7), GradientNoise(17, 1.3, 0.7));
}

TEST(Textures, DeterministicBySeed) {
  for (double u : {0.1, 3.7, -12.25})
    for (double v : {0.3, -2.2}) {
      EXPECT_EQ(NoisePattern(5, u, v), NoisePattern(5, u, v));
      EXPECT_EQ(WoodPattern(5, u, v), WoodPattern(5, u, v));
    }
  const Stats diff = Sample([](double u, double v) { return std::abs(NoisePattern(5, u, v) - NoisePattern(6, u, v)); });
  EXPECT_GT(diff.mean, 0.02);
  // Rotation turns the pattern: a checker rotated 90 degrees swaps u and v.
  Texture t;
  t.type = Texture::Type::kChecker;
  t.scale = 1.0;
  t.rotation = 90.0;
  Texture t0 = t;
  t0.rotation = 0;
  EXPECT_EQ(EvaluateTexture(t, 0, 0.3, 0.7)[0], EvaluateTexture(t0, 0, 0.7, -0.3)[0]);
}

TEST(Textures, ImageLookupIsRgbBilinearAndTiled) {
  Texture t;
  t.type = Texture::Type::kImage;
  t.scale = 0.4;  // the 2-texel-wide image spans 0.4 m along u, 0.2 m per texel
  t.image = cv::Mat(1, 2, CV_32FC3);
  t.image.at<cv::Vec3f>(0, 0) = cv::Vec3f(1.0f, 0.0f, 0.0f);  // red (RGB)
  t.image.at<cv::Vec3f>(0, 1) = cv::Vec3f(0.0f, 0.0f, 1.0f);  // blue
  const cv::Vec3d at_red = EvaluateTexture(t, 0, 0.1, 0.0), at_blue = EvaluateTexture(t, 0, 0.3, 0.0);
  EXPECT_NEAR(at_red[0], 1.0, 1e-9);
  EXPECT_NEAR(at_blue[2], 1.0, 1e-9);
  const cv::Vec3d mid = EvaluateTexture(t, 0, 0.2, 0.0);  // halfway between the texel centres
  EXPECT_NEAR(mid[0], 0.5, 1e-9);
  EXPECT_NEAR(mid[2], 0.5, 1e-9);
  const cv::Vec3d tiled = EvaluateTexture(t, 0, 0.1 + 0.4 * 3, 0.2 * 5);
  EXPECT_NEAR(tiled[0], 1.0, 1e-9);
}

TEST(Textures, ImageTextureThroughTheSceneFile) {
  // A pure red PNG on the floor: the floor renders red.
  const std::string dir = testing::TestDir("image_texture");
  std::filesystem::create_directories(dir);
  cv::Mat red(8, 8, CV_8UC3, cv::Scalar(0, 0, 255));  // BGR
  ASSERT_TRUE(cv::imwrite(dir + "/red.png", red));
  nlohmann::json j = nlohmann::json::parse(ReadFile(testing::SceneFile("no_box")));
  j["floor"]["material"] = {{"color", {0.8, 0.8, 0.8}}, {"texture", {{"type", "image"}, {"path", "red.png"}, {"scale", 0.5}}}};
  j["camera"]["width"] = 64, j["camera"]["height"] = 48, j["camera"]["fx"] = j["camera"]["fy"] = 60.0;
  j["camera"]["cx"] = 31.5, j["camera"]["cy"] = 23.5;
  std::ofstream(dir + "/scene.json") << j.dump();
  const Scene s = LoadScene(dir + "/scene.json");
  ASSERT_EQ(s.floor.material.texture.type, Texture::Type::kImage);
  const StereoPair p = RenderStereoPair(s, {false});
  const cv::Vec3f px = p.radiance_left.at<cv::Vec3f>(40, 32);  // BGR, floor
  // scene.h: Texture::image is linear RGB (cv::imread gives BGR: the parser must
  // convert with cv::cvtColor(..., cv::COLOR_BGR2RGB)).
  EXPECT_GT(px[2], 0.1f) << "red channel of a red floor (is Texture::image BGR instead of RGB?)";
  EXPECT_LT(px[0], 1e-6f) << "blue channel of a red floor (is Texture::image BGR instead of RGB?)";
  EXPECT_LT(px[1], 1e-6f);
}

}  // namespace textures_test
}  // namespace
}  // namespace stepover::render
