// Soft-shadow noise (issue 10): the per-pixel variance, over seeds, of the rendered
// radiance in the sun's penumbra on an untextured floor, for the renderer's sampling of
// the pixel and the sun's disc. A fixed scene with only the seed changed: a pixel's
// variance over seeds is its estimator's noise. Penumbra pixels: floor pixels (3x3
// interior of the floor mask) whose mean lies between the umbra and full light, 5 %
// of the contrast from either end. Prints, per configuration, the penumbra pixel count,
// the RMS noise in % of the lit-umbra contrast and the mean radiance over the
// penumbra; --save DIR writes each configuration's mean and variance images (red
// channel, PFM), --compare DIR compares this build's mean images with a saved run's
// (another revision of the renderer): the difference summed over every floor pixel (no
// selection by either run's noisy means; lit and umbra pixels are noise-free) per
// penumbra pixel, with its standard error: same expected radiance within the noise.
// --shadow-rays N overrides the scenes' render.shadow_rays.
//   penumbra_noise [--seeds N] [--shadow-rays N] [--save DIR] [--compare DIR]
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/image_io.h"
#include "core/threads.h"
#include "render/scene.h"
#include "render/stereo_pair.h"

namespace {

using namespace stepover;
using namespace stepover::render;

struct Config {
  const char* scene;
  double angular_diameter;  // degrees
  int spp;
};

std::string Tag(const Config& c) {
  char b[128];
  std::snprintf(b, sizeof b, "%s_sun%.1f_spp%d", c.scene, c.angular_diameter, c.spp);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  stepover::ConfigureProcessAllocator();  // as the stepover program does
  int seeds = 24, shadow_rays = 0;
  std::string save, compare;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seeds") && i + 1 < argc) seeds = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--save") && i + 1 < argc) save = argv[++i];
    else if (!std::strcmp(argv[i], "--compare") && i + 1 < argc) compare = argv[++i];
    else if (!std::strcmp(argv[i], "--shadow-rays") && i + 1 < argc) shadow_rays = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: penumbra_noise [--seeds N] [--shadow-rays N] [--save DIR] [--compare DIR]\n");
      return 2;
    }
  }
  ThreadLimit limit(0);
  std::printf("%s\n", ToMarkdown(CurrentEnvironment(limit.threads())).c_str());
  const Config configs[] = {{"paper_box", 0.5, 1}, {"paper_box", 0.5, 4}, {"low_sun_shadow", 0.5, 1},
                            {"low_sun_shadow", 0.5, 4}, {"paper_box", 2.0, 1},   {"paper_box", 2.0, 4}};
  std::printf("| scene | sun (deg) | spp | penumbra px | RMS noise (%% of contrast) | mean (%% of contrast) |%s\n",
              compare.empty() ? "" : " mean - saved mean (% of contrast) | standard error |");
  std::printf("|---|---|---|---|---|---|%s\n", compare.empty() ? "" : "---|---|");
  for (const Config& c : configs) {
    Scene s = LoadScene(std::string(STEPOVER_SOURCE_DIR) + "/scenes/" + c.scene + ".json");
    s.floor.material.texture.type = Texture::Type::kNone;
    for (BoxSpec& b : s.boxes) b.material.texture.type = Texture::Type::kNone;
    s.sun.angular_diameter = c.angular_diameter;
    s.render.spp = c.spp;
    if (shadow_rays > 0) s.render.shadow_rays = shadow_rays;
    cv::Mat sum, sum2, mask;
    for (int k = 0; k < seeds; ++k) {
      s.seed = 1000 + k;
      const StereoPair p = RenderStereoPair(s, {false});
      cv::Mat red;
      cv::extractChannel(p.radiance_left, red, 2);
      red.convertTo(red, CV_64F);
      if (sum.empty()) sum = cv::Mat::zeros(red.size(), CV_64F), sum2 = sum.clone(), mask = p.mask_left.clone();
      sum += red;
      sum2 += red.mul(red);
    }
    const cv::Mat mean = sum / seeds;
    const cv::Mat var = (sum2 - sum.mul(sum) / seeds) / (seeds - 1);
    // The floor's red radiance in full light and in the umbra (renderer.h's convention).
    const double a = s.floor.material.color[0];
    const double umbra = a * s.ambient.radiance * s.ambient.color[0];
    const double lit = umbra + a / kPi * s.sun.irradiance * s.sun.color[0] * std::sin(Deg2Rad(s.sun.elevation));
    const double contrast = lit - umbra;
    long n = 0;
    double var_sum = 0, mean_sum = 0, diff_sum = 0, diff_var = 0;
    cv::Mat saved, saved_var;
    if (!compare.empty()) {
      saved = ReadPfm(compare + "/" + Tag(c) + "_mean.pfm");
      saved_var = ReadPfm(compare + "/" + Tag(c) + "_var.pfm");
    }
    for (int y = 1; y + 1 < mean.rows; ++y)
      for (int x = 1; x + 1 < mean.cols; ++x) {
        bool floor = true;
        for (int j = -1; j <= 1 && floor; ++j)
          for (int i = -1; i <= 1 && floor; ++i) floor = mask.at<uint16_t>(y + j, x + i) == 0;
        if (!floor) continue;
        const double m = mean.at<double>(y, x);
        if (!saved.empty()) {
          diff_sum += m - saved.at<float>(y, x);
          diff_var += (var.at<double>(y, x) + saved_var.at<float>(y, x)) / seeds;
        }
        if (m < umbra + 0.05 * contrast || m > lit - 0.05 * contrast) continue;
        ++n;
        var_sum += var.at<double>(y, x);
        mean_sum += m;
      }
    const double rms = n ? std::sqrt(var_sum / n) / contrast * 100 : 0;
    std::printf("| %s | %.1f | %d | %ld | %.2f | %.2f |", c.scene, c.angular_diameter, c.spp, n, rms,
                n ? (mean_sum / n - umbra) / contrast * 100 : 0.0);
    if (!compare.empty())
      std::printf(" %+.2f | %.2f |", n ? diff_sum / n / contrast * 100 : 0.0,
                  n ? std::sqrt(diff_var) / n / contrast * 100 : 0.0);
    std::printf("\n");
    std::fflush(stdout);
    if (!save.empty()) {
      MakeDirs(save);
      cv::Mat m32, v32;
      mean.convertTo(m32, CV_32F);
      var.convertTo(v32, CV_32F);
      WritePfm(save + "/" + Tag(c) + "_mean.pfm", m32);
      WritePfm(save + "/" + Tag(c) + "_var.pfm", v32);
    }
  }
  return 0;
}
