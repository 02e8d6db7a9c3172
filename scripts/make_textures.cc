// Makes the image textures of scenes/textures/ (floors of the broad sweep): periodic
// (they tile without seams), 8-bit sRGB PNG, deterministic. Photographs would be better
// and none are allowed in the tree, so these imitate common floors: gravel, concrete,
// a woven rug and asphalt.
//
//   g++ -O2 -std=c++17 scripts/make_textures.cc -o /tmp/make_textures $(pkg-config --cflags --libs opencv4)
//   /tmp/make_textures scenes/textures
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace {

constexpr int kSize = 512;

uint64_t Mix(uint64_t z) {
  z += 0x9e3779b97f4a7c15ull;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}
double Unit(uint64_t h) { return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0); }
double Hash2(int seed, int x, int y) { return Unit(Mix(Mix(seed * 7919ull + x) * 31ull + y)); }

// Periodic value noise with `cells` lattice cells across the image (smoothstep).
double ValueNoise(int seed, double x, double y, int cells) {
  const double fx = x * cells / kSize, fy = y * cells / kSize;
  const int x0 = static_cast<int>(std::floor(fx)), y0 = static_cast<int>(std::floor(fy));
  const double tx = fx - x0, ty = fy - y0;
  const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
  auto at = [&](int i, int j) { return Hash2(seed, ((i % cells) + cells) % cells, ((j % cells) + cells) % cells); };
  const double a = at(x0, y0), b = at(x0 + 1, y0), c = at(x0, y0 + 1), d = at(x0 + 1, y0 + 1);
  return (1 - sy) * ((1 - sx) * a + sx * b) + sy * ((1 - sx) * c + sx * d);
}

double Fractal(int seed, double x, double y, int cells, int octaves) {
  double s = 0, w = 0.5, n = 0;
  for (int o = 0; o < octaves; ++o, cells *= 2, w *= 0.5) s += w * ValueNoise(seed + o, x, y, cells), n += w;
  return s / n;
}

cv::Vec3d Clamp(cv::Vec3d v) {
  for (int c = 0; c < 3; ++c) v[c] = std::min(1.0, std::max(0.0, v[c]));
  return v;
}

// Pebbles: a periodic Voronoi diagram of jittered grid points, each stone its own
// tone, darker towards its rim, with dark gaps between stones and fine grain.
cv::Vec3d Gravel(int x, int y) {
  const int cells = 24;
  const double cs = double(kSize) / cells;
  double d1 = 1e9, d2 = 1e9;
  int best = 0;
  const int cx = static_cast<int>(x / cs), cy = static_cast<int>(y / cs);
  for (int j = cy - 2; j <= cy + 2; ++j)
    for (int i = cx - 2; i <= cx + 2; ++i) {
      const int wi = ((i % cells) + cells) % cells, wj = ((j % cells) + cells) % cells;
      const double px = (i + 0.15 + 0.7 * Hash2(1, wi, wj)) * cs, py = (j + 0.15 + 0.7 * Hash2(2, wi, wj)) * cs;
      const double d = std::hypot(x - px, y - py);
      if (d < d1) d2 = d1, d1 = d, best = wj * cells + wi;
      else if (d < d2) d2 = d;
    }
  const double edge = (d2 - d1) / cs;  // 0 on a boundary
  const double tone = 0.35 + 0.5 * Unit(Mix(best * 3 + 1));
  const double warm = 0.08 * (Unit(Mix(best * 3 + 2)) - 0.5);
  const double rim = std::min(1.0, edge * 3.0);
  const double grain = 0.08 * (Fractal(5, x, y, 64, 3) - 0.5);
  const double v = edge < 0.06 ? 0.12 : tone * (0.75 + 0.25 * rim) + grain;
  return Clamp({v * (1 + warm), v, v * (1 - warm)});
}

// Concrete: low-contrast cloudy tone, fine grain and sparse dark pores.
cv::Vec3d Concrete(int x, int y) {
  const double cloud = Fractal(11, x, y, 4, 5);
  const double grain = Fractal(17, x, y, 128, 2);
  const double pore = Hash2(23, x, y) > 0.9985 ? -0.25 : 0.0;
  const double v = 0.55 + 0.12 * (cloud - 0.5) + 0.06 * (grain - 0.5) + pore;
  return Clamp({v, v * 0.99, v * 0.96});
}

// A woven rug: two thread directions, colour bands in the weft, a little fuzz.
cv::Vec3d Rug(int x, int y) {
  const double pitch = 8.0;  // px per thread
  const double u = x / pitch, v = y / pitch;
  const bool over = ((static_cast<int>(std::floor(u)) + static_cast<int>(std::floor(v))) & 1) != 0;
  const double across = over ? u - std::floor(u) : v - std::floor(v);
  const double thread = 0.65 + 0.35 * std::sin(3.14159265358979 * across);
  const int band = static_cast<int>(std::floor(y / 64.0)) % 4;
  static const cv::Vec3d kColours[4] = {{0.55, 0.18, 0.12}, {0.62, 0.52, 0.30}, {0.20, 0.25, 0.45}, {0.60, 0.55, 0.50}};
  const cv::Vec3d base = over ? kColours[band] : cv::Vec3d(0.50, 0.45, 0.38);
  const double fuzz = 0.12 * (Fractal(31, x, y, 128, 2) - 0.5);
  return Clamp(base * (thread + fuzz));
}

// Asphalt: dark fine grain with sparse bright chippings.
cv::Vec3d Asphalt(int x, int y) {
  const double grain = Fractal(41, x, y, 128, 3);
  const double chip = Fractal(43, x, y, 96, 1) > 0.8 ? 0.25 : 0.0;
  const double v = 0.18 + 0.16 * (grain - 0.5) + chip;
  return Clamp({v, v, v * 1.03});
}

double SrgbEncode(double x) { return x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055; }

void Write(const std::string& dir, const char* name, cv::Vec3d (*f)(int, int)) {
  cv::Mat img(kSize, kSize, CV_8UC3);
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x) {
      const cv::Vec3d rgb = f(x, y);  // linear albedo
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(std::lround(255 * SrgbEncode(rgb[2]))),
                                          static_cast<uchar>(std::lround(255 * SrgbEncode(rgb[1]))),
                                          static_cast<uchar>(std::lround(255 * SrgbEncode(rgb[0]))));
    }
  const std::string path = dir + "/" + name + ".png";
  if (!cv::imwrite(path, img, {cv::IMWRITE_PNG_COMPRESSION, 9})) {
    std::fprintf(stderr, "cannot write %s\n", path.c_str());
    std::exit(1);
  }
  std::printf("%s\n", path.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
    return 2;
  }
  Write(argv[1], "gravel", Gravel);
  Write(argv[1], "concrete", Concrete);
  Write(argv[1], "rug", Rug);
  Write(argv[1], "asphalt", Asphalt);
  return 0;
}
