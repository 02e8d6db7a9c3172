// Shading (renderer.h's radiometric convention): a lit Lambertian floor has radiance
// albedo / pi * E * cos + albedo * L_amb, a point in the umbra albedo * L_amb; a
// point-like sun (angular_diameter 0) casts hard shadows, a wide one a penumbra.
#include <cmath>

#include <gtest/gtest.h>

#include "render/stereo_pair.h"
#include "test_scenes.h"

namespace stepover::render {
namespace {
namespace shading_test {

Scene PlainScene(double angular_diameter) {
  Scene s = testing::SmallScene("low_sun_shadow", 0.5, 1);
  s.floor.material.color = cv::Vec3d(0.5, 0.4, 0.3);
  s.floor.material.texture.type = Texture::Type::kNone;
  s.boxes[0].material.texture.type = Texture::Type::kNone;
  s.sun.angular_diameter = angular_diameter;
  s.render.shadow_rays = 16;
  return s;
}

TEST(Shading, LitAndShadowedFloorMatchTheConvention) {
  const Scene s = PlainScene(0.0);
  const StereoPair p = RenderStereoPair(s, {false});
  const double cosine = std::sin(Deg2Rad(s.sun.elevation));  // floor normal is +Z
  long lit = 0, shadow = 0, other = 0;
  for (int y = 0; y < p.radiance_left.rows; ++y)
    for (int x = 0; x < p.radiance_left.cols; ++x) {
      if (p.mask_left.at<uint16_t>(y, x) != 0) continue;
      // Floor pixels away from the box's outline (its antialiased edge samples).
      bool interior = x > 0 && y > 0 && x + 1 < p.mask_left.cols && y + 1 < p.mask_left.rows;
      for (int j = -1; j <= 1 && interior; ++j)
        for (int k = -1; k <= 1 && interior; ++k) interior = p.mask_left.at<uint16_t>(y + j, x + k) == 0;
      if (!interior) continue;
      const cv::Vec3f L = p.radiance_left.at<cv::Vec3f>(y, x);
      bool is_lit = true, is_shadow = true;
      for (int c = 0; c < 3; ++c) {  // radiance is BGR, colours RGB
        const double a = s.floor.material.color[2 - c];
        const double amb = a * s.ambient.radiance * s.ambient.color[2 - c];
        const double sun = a / kPi * s.sun.irradiance * s.sun.color[2 - c] * cosine;
        is_lit = is_lit && std::abs(L[c] - (amb + sun)) < 1e-5;
        is_shadow = is_shadow && std::abs(L[c] - amb) < 1e-5;
      }
      lit += is_lit, shadow += is_shadow, other += !is_lit && !is_shadow;
    }
  std::printf("hard sun: %ld lit, %ld umbra, %ld other floor pixels\n", lit, shadow, other);
  EXPECT_GT(lit, 50000);
  EXPECT_GT(shadow, 500);  // the long evening shadow
  // A point sun and one sample per pixel: every floor pixel is either lit or not.
  EXPECT_EQ(other, 0);
}

TEST(Shading, WideSunGivesPenumbra) {
  const StereoPair hard = RenderStereoPair(PlainScene(0.0), {false});
  const StereoPair soft = RenderStereoPair(PlainScene(4.0), {false});
  // Shadowed floor pixels (darker than fully lit) in both; the soft one has many
  // partial values between umbra and full light.
  auto count_partial = [](const StereoPair& p, const Scene& s) {
    const double a = s.floor.material.color[0];  // red channel (BGR index 2)
    const double amb = a * s.ambient.radiance * s.ambient.color[0];
    const double full = amb + a / kPi * s.sun.irradiance * s.sun.color[0] * std::sin(Deg2Rad(s.sun.elevation));
    long partial = 0;
    for (int y = 0; y < p.radiance_left.rows; ++y)
      for (int x = 0; x < p.radiance_left.cols; ++x) {
        if (p.mask_left.at<uint16_t>(y, x) != 0) continue;
        const double r = p.radiance_left.at<cv::Vec3f>(y, x)[2];
        partial += r > amb + 0.02 * (full - amb) && r < full - 0.02 * (full - amb);
      }
    return partial;
  };
  const long hard_partial = count_partial(hard, PlainScene(0.0)), soft_partial = count_partial(soft, PlainScene(4.0));
  std::printf("partially lit floor pixels: hard %ld, soft %ld\n", hard_partial, soft_partial);
  EXPECT_LT(hard_partial, 100);  // only at the box's outline
  EXPECT_GT(soft_partial, 10 * std::max(1L, hard_partial));
}

TEST(Shading, NoSunIsAmbientOnly) {
  Scene s = PlainScene(0.0);
  s.has_sun = false;
  const StereoPair p = RenderStereoPair(s, {false});
  const cv::Vec3f L = p.radiance_left.at<cv::Vec3f>(p.radiance_left.rows - 5, 5);
  EXPECT_NEAR(L[2], 0.5 * s.ambient.radiance * s.ambient.color[0], 1e-6);
}

}  // namespace shading_test
}  // namespace
}  // namespace stepover::render
