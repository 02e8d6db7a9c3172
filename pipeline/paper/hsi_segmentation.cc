#include "pipeline/paper/hsi_segmentation.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/geometry.h"
#include "core/stage_timer.h"

namespace stepover::pipeline {

void HsiSegmentationOptions::Check() const {
  STEPOVER_CHECK_GE(neighbourhood, 1);
  STEPOVER_CHECK_GT(hue_threshold, 0);
  STEPOVER_CHECK_LE(hue_threshold, 180);
  STEPOVER_CHECK_GT(saturation_threshold, 0);
  STEPOVER_CHECK_LE(saturation_threshold, 1);
  STEPOVER_CHECK_GE(floor_spread_quantile, 0);
  STEPOVER_CHECK_LE(floor_spread_quantile, 1);
  STEPOVER_CHECK_GT(floor_spread_factor, 0);
  STEPOVER_CHECK_GT(patch_width_frac, 0);
  STEPOVER_CHECK_LE(patch_width_frac, 1);
  STEPOVER_CHECK_GT(patch_height_frac, 0);
  STEPOVER_CHECK_LE(patch_height_frac, 1);
  STEPOVER_CHECK_GE(patch_bottom_margin, 0);
  STEPOVER_CHECK_GE(min_saturation_for_hue, 0);
  STEPOVER_CHECK_LT(min_saturation_for_hue, 1);
  STEPOVER_CHECK_GT(intensity_threshold, 0);
  STEPOVER_CHECK_GE(shadow_min_ratio, 0);
  STEPOVER_CHECK_LT(shadow_min_ratio, shadow_max_ratio);
  STEPOVER_CHECK_LE(shadow_max_ratio, 1);
  STEPOVER_CHECK_GE(shadow_chroma_tol, 0);
  STEPOVER_CHECK_GE(open_kernel, 0);
  STEPOVER_CHECK_GE(close_kernel, 0);
  STEPOVER_CHECK_GE(boundary_refine, 0);
  STEPOVER_CHECK_GE(min_component_area, 1);
  STEPOVER_CHECK_GT(path_half_width, 0);
  STEPOVER_CHECK_GT(path_width_frac, 0);
  STEPOVER_CHECK_LE(path_width_frac, 1);
}

nlohmann::json HsiSegmentationResult::Figures() const {
  return {{"mask_area", mask_area},
          {"components", components},
          {"bbox", {bbox.x, bbox.y, bbox.width, bbox.height}},
          {"floor_patch", {floor.patch.x, floor.patch.y, floor.patch.width, floor.patch.height}},
          {"HA_deg", floor.hue_mean},
          {"SA", floor.saturation_mean},
          {"IA", floor.intensity_mean},
          {"floor_hue_defined", floor.hue_defined},
          {"hue_threshold_deg", floor.hue_threshold},
          {"saturation_threshold", floor.saturation_threshold},
          {"shadow_pixels", shadow_pixels},
          {"hue_undefined_pixels", hue_undefined_pixels}};
}

namespace {

// A direct-mapped cache of a function of one 32-bit key (a colour, a hue's bits): an image
// holds far fewer distinct colours than pixels, and its trigonometry (acos, cos, sin) is
// most of the HSI's cost. The value is the function's own, bit for bit: a hit returns what
// a miss computed for the same key.
// An empty slot holds kEmpty, a key no colour (24 bits) takes and a NaN's bits, which no
// hue has; a key equal to it is computed every time.
template <typename Value>
class KeyCache {
 public:
  template <typename F>
  Value Get(uint32_t key, F&& compute) {
    if (key == kEmpty) return compute();
    const uint32_t slot = (key * 2654435761u) >> (32 - kBits);
    if (keys_[slot] != key) {
      keys_[slot] = key;
      values_[slot] = compute();
    }
    return values_[slot];
  }

 private:
  static constexpr int kBits = 16;
  static constexpr uint32_t kEmpty = 0xFFFFFFFFu;
  std::vector<uint32_t> keys_ = std::vector<uint32_t>(size_t{1} << kBits, kEmpty);
  // A value is read only after its slot's key was set with it: left uninitialised.
  std::unique_ptr<Value[]> values_{new Value[size_t{1} << kBits]};
};

// A colour's HSI (eq. 1) and the unit vector of its hue, as floats.
struct ColourHsi {
  float h, s, i, c, sn;
};

ColourHsi ComputeHsi(const cv::Vec3b& c) {
  const double B = c[0] / 255.0, G = c[1] / 255.0, R = c[2] / 255.0;
  const double sum = R + G + B;
  // Eq. 1: H = acos(((R-G)+(R-B))/2 / sqrt((R-G)^2 + (R-B)(G-B))), 360 - H when B > G.
  const double num = 0.5 * ((R - G) + (R - B));
  const double den = std::sqrt((R - G) * (R - G) + (R - B) * (G - B));
  double hd = 0;
  if (den > 1e-12) {
    hd = Rad2Deg(std::acos(std::clamp(num / den, -1.0, 1.0)));
    if (B > G) hd = 360.0 - hd;
  }
  const double s = sum > 1e-12 ? 1.0 - 3.0 * std::min({R, G, B}) / sum : 0.0;
  ColourHsi out;
  out.h = static_cast<float>(hd);
  out.s = static_cast<float>(s);
  out.i = static_cast<float>(sum / 3.0);
  const float a = static_cast<float>(Deg2Rad(out.h));
  out.c = std::cos(a);
  out.sn = std::sin(a);
  return out;
}

uint32_t ColourKey(const cv::Vec3b& c) { return uint32_t{c[0]} | uint32_t{c[1]} << 8 | uint32_t{c[2]} << 16; }

// The HSI of every pixel in planes (CV_32F), and the unit vector of the hue (cos, sin)
// where `unit`.
struct HsiPlanes {
  cv::Mat h, s, i, c, sn;
  HsiPlanes operator()(const cv::Rect& r) const {
    HsiPlanes p{h(r), s(r), i(r), cv::Mat(), cv::Mat()};
    if (!c.empty()) p.c = c(r), p.sn = sn(r);
    return p;
  }
};

HsiPlanes ToHsiPlanes(const cv::Mat& bgr, bool unit) {
  STEPOVER_CHECK(bgr.type() == CV_8UC3);
  HsiPlanes p;
  for (cv::Mat* m : {&p.h, &p.s, &p.i}) m->create(bgr.size(), CV_32F);
  if (unit) p.c.create(bgr.size(), CV_32F), p.sn.create(bgr.size(), CV_32F);
  KeyCache<ColourHsi> colours;  // all five are functions of the colour alone
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3b* in = bgr.ptr<cv::Vec3b>(y);
    float *h = p.h.ptr<float>(y), *s = p.s.ptr<float>(y), *i = p.i.ptr<float>(y);
    float *c = unit ? p.c.ptr<float>(y) : nullptr, *sn = unit ? p.sn.ptr<float>(y) : nullptr;
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b col = in[x];
      const ColourHsi v = colours.Get(ColourKey(col), [&] { return ComputeHsi(col); });
      h[x] = v.h, s[x] = v.s, i[x] = v.i;
      if (unit) c[x] = v.c, sn[x] = v.sn;
    }
  }
  return p;
}

}  // namespace

cv::Mat BgrToHsi(const cv::Mat& bgr) {
  STEPOVER_CHECK(bgr.type() == CV_8UC3);
  cv::Mat hsi(bgr.size(), CV_32FC3);
  KeyCache<ColourHsi> colours;
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3b* in = bgr.ptr<cv::Vec3b>(y);
    cv::Vec3f* out = hsi.ptr<cv::Vec3f>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b col = in[x];
      const ColourHsi v = colours.Get(ColourKey(col), [&] { return ComputeHsi(col); });
      out[x] = cv::Vec3f(v.h, v.s, v.i);
    }
  }
  return hsi;
}

namespace {
// cv::convertTo(CV_32FC3, 1 / 255)'s value of each level, from convertTo itself.
const std::vector<float>& Levels() {
  static const std::vector<float> level = [] {
    cv::Mat ramp(1, 256, CV_8U), f;
    for (int v = 0; v < 256; ++v) ramp.at<uchar>(0, v) = static_cast<uchar>(v);
    ramp.convertTo(f, CV_32F, 1.0 / 255.0);
    return std::vector<float>(f.begin<float>(), f.end<float>());
  }();
  return level;
}

// `r` within `image`, its top-left corner moved to even coordinates (where connected
// components' 2 x 2 labelling blocks fall as over the whole image).
cv::Rect EvenCorner(const cv::Rect& r, const cv::Rect& image) {
  const int x = std::max(image.x, r.x), y = std::max(image.y, r.y);
  return cv::Rect(cv::Point(x & ~1, y & ~1), r.br()) & image;
}

int Reflect(int p, int n) {  // cv::BORDER_REFLECT: fedcba|abcdefgh|hgfedcb
  while (p < 0 || p >= n) p = p < 0 ? -p - 1 : 2 * n - p - 1;
  return p;
}

}  // namespace

MeanColourCursor::MeanColourCursor(const cv::Mat& bgr, int k) : bgr_(bgr), k_(k), cols_(static_cast<size_t>(k)) {
  STEPOVER_CHECK(bgr.type() == CV_8UC3 && k >= 1);
}

cv::Vec3f MeanColourCursor::At(int x, int y) {
  if (y != y_ || x < x_ || x - x_ >= k_) {
    for (int j = 0; j < k_; ++j) cols_[j] = Column(x - k_ / 2 + j, y);
    head_ = 0, x_ = x, y_ = y;
  }
  for (; x_ < x; ++x_) {  // the window's first column goes, the next one comes
    cols_[head_] = Column(x_ + 1 - k_ / 2 + k_ - 1, y);
    head_ = (head_ + 1) % k_;
  }
  double sum[3] = {0, 0, 0};
  for (const cv::Vec3d& c : cols_)
    for (int ch = 0; ch < 3; ++ch) sum[ch] += c[ch];
  const double scale = 1.0 / (k_ * k_);  // cv::boxFilter's normalisation
  return cv::Vec3f(static_cast<float>(sum[0] * scale), static_cast<float>(sum[1] * scale),
                   static_cast<float>(sum[2] * scale));
}

cv::Vec3d MeanColourCursor::Column(int xc, int y) const {
  const std::vector<float>& level = Levels();
  const int xr = Reflect(xc, bgr_.cols);
  cv::Vec3d s(0, 0, 0);
  for (int dy = 0; dy < k_; ++dy) {
    const cv::Vec3b c = bgr_.ptr<cv::Vec3b>(Reflect(y - k_ / 2 + dy, bgr_.rows))[xr];
    for (int ch = 0; ch < 3; ++ch) s[ch] += level[c[ch]];
  }
  return s;
}

namespace {

// Per-pixel quantities averaged over the neighbourhood W (eq. 3). The mean hue (circular:
// the direction of the mean unit vector, whose atan2 most pixels never need, see HueTest)
// and the chromaticity are taken from these where they are used.
struct Means {
  cv::Mat h;     // linear mean hue (CV_32F; only without circular_hue)
  cv::Mat c, s;  // mean (cos, sin) of the hue (CV_32F; only with circular_hue)
  cv::Mat sat, i;
  cv::Mat image;  // the BGR image, for the mean colour of the few pixels that need it
  int k = 1;
};

// The mean hue of a pixel (circular_hue), in degrees [0, 360), as a float.
float CircularHue(float c, float s) {
  double a = Rad2Deg(std::atan2(s, c));
  if (a < 0) a += 360.0;
  return static_cast<float>(a);
}

// Normalised rg chromaticity of a mean colour (shadow rule).
cv::Vec2f Chroma(const cv::Vec3f& v) {
  const float sum = std::max(v[0] + v[1] + v[2], 1e-6f);
  return cv::Vec2f(v[2] / sum, v[1] / sum);
}

// BoxMeanPlane's rows: the k rows' sums per column, then k of those per pixel, in double.
inline __attribute__((always_inline)) void BoxRowsBody(const float* const* rows, int k, int w, double scale, double* v,
                                                       float* out) {
  const int a = k / 2;
  double* c = v + a;  // c[x] for x in [-a, w + k - 1 - a)
  if (k == 4) {  // the default neighbourhood, in loops the compiler takes to SIMD lanes
    const float *r0 = rows[0], *r1 = rows[1], *r2 = rows[2], *r3 = rows[3];
    for (int x = 0; x < w; ++x) c[x] = ((double{r0[x]} + r1[x]) + r2[x]) + r3[x];
  } else {
    for (int x = 0; x < w; ++x) {
      double t = 0;
      for (int j = 0; j < k; ++j) t += rows[j][x];
      c[x] = t;
    }
  }
  for (int p = 0; p < a; ++p) v[p] = c[Reflect(p - a, w)];
  for (int p = a + w; p < w + k - 1; ++p) v[p] = c[Reflect(p - a, w)];
  if (k == 4) {
    for (int x = 0; x < w; ++x) out[x] = static_cast<float>((((v[x] + v[x + 1]) + v[x + 2]) + v[x + 3]) * scale);
  } else {
    for (int x = 0; x < w; ++x) {
      double t = 0;
      for (int j = 0; j < k; ++j) t += v[x + j];
      out[x] = static_cast<float>(t * scale);
    }
  }
}
#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("avx2"))) void BoxRowsAvx2(const float* const* rows, int k, int w, double scale, double* v,
                                                 float* out) {
  BoxRowsBody(rows, k, w, scale, v, out);
}
#endif
void BoxRows(const float* const* rows, int k, int w, double scale, double* v, float* out) {
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool avx2 = __builtin_cpu_supports("avx2");
  if (avx2) return BoxRowsAvx2(rows, k, w, scale, v, out);
#endif
  BoxRowsBody(rows, k, w, scale, v, out);
}

}  // namespace

cv::Mat BoxMeanPlane(const cv::Mat& plane, int k) {
  STEPOVER_CHECK(plane.type() == CV_32F && k >= 1);
  cv::Mat out(plane.size(), CV_32F);
  std::vector<double> v(static_cast<size_t>(plane.cols + k - 1));
  std::vector<const float*> rows(static_cast<size_t>(k));
  const double scale = 1.0 / (k * k);  // cv::boxFilter's normalisation
  for (int y = 0; y < plane.rows; ++y) {
    for (int j = 0; j < k; ++j) rows[j] = plane.ptr<float>(Reflect(y - k / 2 + j, plane.rows));
    BoxRows(rows.data(), k, plane.cols, scale, v.data(), out.ptr<float>(y));
  }
  return out;
}

namespace {

// The means over `bgr` and its planes (views or whole images: the border is reflected at
// their own edges). S, I and the hue's unit vector by BoxMeanPlane (their windows' sums
// are exact in double, see there), the linear hue by cv::blur.
Means NeighbourhoodMeans(const cv::Mat& bgr, const HsiPlanes& hsi, const HsiSegmentationOptions& o) {
  Means m;
  m.sat = BoxMeanPlane(hsi.s, o.neighbourhood);
  m.i = BoxMeanPlane(hsi.i, o.neighbourhood);
  if (o.circular_hue) {
    STEPOVER_CHECK(!hsi.c.empty());
    m.c = BoxMeanPlane(hsi.c, o.neighbourhood);
    m.s = BoxMeanPlane(hsi.sn, o.neighbourhood);
  } else {
    cv::blur(hsi.h, m.h, cv::Size(o.neighbourhood, o.neighbourhood), cv::Point(-1, -1),
             cv::BORDER_REFLECT | cv::BORDER_ISOLATED);
  }
  m.image = bgr;
  m.k = o.neighbourhood;
  return m;
}

cv::Rect ReferencePatch(const cv::Size& size, const HsiSegmentationOptions& o) {
  cv::Rect r;
  if (o.patch_width > 0 && o.patch_height > 0 && o.patch_x >= 0 && o.patch_y >= 0) {
    r = cv::Rect(o.patch_x, o.patch_y, o.patch_width, o.patch_height);
  } else {
    const int w = std::max(1, static_cast<int>(std::lround(o.patch_width_frac * size.width)));
    const int h = std::max(1, static_cast<int>(std::lround(o.patch_height_frac * size.height)));
    r = cv::Rect((size.width - w) / 2, size.height - o.patch_bottom_margin - h, w, h);
  }
  return r & cv::Rect(0, 0, size.width, size.height);
}

// Eq. 2: the floor patch's mean hue HA and saturation SA (and IA, chromaticity).
FloorReference MeasureFloor(const HsiPlanes& hsi, const Means& m, const cv::Rect& patch,
                            const HsiSegmentationOptions& o) {
  FloorReference f;
  f.patch = patch;
  double c = 0, s = 0, hsum = 0, ssum = 0, isum = 0, rsum = 0, gsum = 0;
  MeanColourCursor colour(m.image, m.k);
  const double n = static_cast<double>(patch.area());
  for (int y = patch.y; y < patch.y + patch.height; ++y)
    for (int x = patch.x; x < patch.x + patch.width; ++x) {
      const cv::Vec3f v(hsi.h.at<float>(y, x), hsi.s.at<float>(y, x), hsi.i.at<float>(y, x));
      c += std::cos(Deg2Rad(v[0]));
      s += std::sin(Deg2Rad(v[0]));
      hsum += v[0];
      ssum += v[1];
      isum += v[2];
      const cv::Vec2f rg = Chroma(colour.At(x, y));
      rsum += rg[0];
      gsum += rg[1];
    }
  if (o.circular_hue) {
    f.hue_mean = Rad2Deg(std::atan2(s, c));
    if (f.hue_mean < 0) f.hue_mean += 360.0;
  } else {
    f.hue_mean = hsum / n;
  }
  f.saturation_mean = ssum / n;
  f.intensity_mean = isum / n;
  f.chroma = cv::Vec2d(rsum / n, gsum / n);
  f.hue_defined = f.saturation_mean >= o.min_saturation_for_hue;
  f.hue_threshold = o.hue_threshold;
  f.saturation_threshold = o.saturation_threshold;
  if (o.floor_spread_quantile > 0 && patch.area() > 0) {
    // F and G of the patch's own pixels, from their W means as Classify sees them.
    std::vector<double> F, G;
    F.reserve(patch.area()), G.reserve(patch.area());
    const double cm = std::cos(Deg2Rad(f.hue_mean)), sm = std::sin(Deg2Rad(f.hue_mean));
    for (int y = patch.y; y < patch.y + patch.height; ++y)
      for (int x = patch.x; x < patch.x + patch.width; ++x) {
        const double s_mean = m.sat.at<float>(y, x);
        G.push_back(std::abs(s_mean - f.saturation_mean));
        if (!f.hue_defined || s_mean < o.min_saturation_for_hue) continue;  // judged without hue
        double d;
        if (o.circular_hue) {
          const double c = m.c.at<float>(y, x), sn = m.s.at<float>(y, x), norm = std::hypot(c, sn);
          if (!(norm > 1e-6)) continue;
          d = Rad2Deg(std::acos(std::clamp((c * cm + sn * sm) / norm, -1.0, 1.0)));
        } else {
          d = std::abs(m.h.at<float>(y, x) - f.hue_mean);
        }
        F.push_back(d);
      }
    auto quantile = [&](std::vector<double>& v) {
      if (v.empty()) return 0.0;
      const size_t k = std::min(v.size() - 1, static_cast<size_t>(o.floor_spread_quantile * (v.size() - 1) + 0.5));
      std::nth_element(v.begin(), v.begin() + k, v.end());
      return v[k];
    };
    f.hue_threshold = std::min(180.0, std::max(o.hue_threshold, o.floor_spread_factor * quantile(F)));
    f.saturation_threshold = std::min(1.0, std::max(o.saturation_threshold, o.floor_spread_factor * quantile(G)));
  }
  return f;
}

// The options with eq. 4's thresholds as the floor reference records them.
HsiSegmentationOptions WithFloorThresholds(const HsiSegmentationOptions& o, const FloorReference& f) {
  HsiSegmentationOptions out = o;
  if (f.hue_threshold > 0) out.hue_threshold = f.hue_threshold;
  if (f.saturation_threshold > 0) out.saturation_threshold = f.saturation_threshold;
  return out;
}

// Eq. 4's hue test, F >= hue_threshold, for the circular mean hue (c, s) of a pixel. F is
// the angle between the pixel's mean hue and the floor's, so most pixels are decided by
// the cosine of that angle, cos F = (c, s) . (cos HA, sin HA) / |(c, s)|, in double; within
// 1e-5 of cos(hue_threshold) (an angle of 1e-5 rad or more, far above the float hue's
// rounding) the hue itself decides, as computed everywhere before: the same decisions.
class HueTest {
 public:
  HueTest(const FloorReference& f, const HsiSegmentationOptions& o)
      : hue_mean_(f.hue_mean), threshold_(o.hue_threshold), cos_threshold_(std::cos(Deg2Rad(o.hue_threshold))),
        cm_(std::cos(Deg2Rad(f.hue_mean))), sm_(std::sin(Deg2Rad(f.hue_mean))) {}
  bool Far(float c, float s) const {
    const double norm = std::sqrt(double{c} * c + double{s} * s);
    if (norm > 1e-6) {
      const double cos_f = (c * cm_ + s * sm_) / norm;
      if (cos_f > cos_threshold_ + kMargin) return false;
      if (cos_f < cos_threshold_ - kMargin) return true;
    }
    return Exact(CircularHue(c, s));
  }
  // F from a hue in degrees (the linear mean, or the circular one).
  bool Exact(double h, bool circular = true) const {
    double F = std::abs(h - hue_mean_);
    if (circular) F = std::min(F, 360.0 - F);
    return F >= threshold_;
  }

 private:
  static constexpr double kMargin = 1e-5;
  double hue_mean_, threshold_, cos_threshold_, cm_, sm_;
};

// The smallest float v with pred(v) true, for pred monotone (false, then true) upwards
// from `start`'s side; with `down`, the largest with pred true for pred true, then false.
template <typename Pred>
float FloatEdge(Pred pred, float start, bool down) {
  const float away = down ? std::numeric_limits<float>::infinity() : -std::numeric_limits<float>::infinity();
  float v = start;
  while (pred(v)) v = std::nextafter(v, away);      // out of the true side
  while (!pred(v)) v = std::nextafter(v, -away);    // and back in: the first true
  return v;
}

// The float pass of Classify over one row (branch-free, without a root, so that the
// compiler takes it to SIMD lanes): 0 floor, 1 obstacle before the shadow rule, 2 for the
// rule itself. See Classify.
struct FastClassify {
  float s_hi = 0, s_lo = 0, s_min = 0, cm = 0, sm = 0, lo2 = 0, hi2 = 0;
  int all_hue = 0, defined = 0, lo_pos = 0, hi_pos = 0;
  void Row(const float* __restrict sp, const float* __restrict cp, const float* __restrict snp,
           uchar* __restrict code, int n) const {
    for (int x = 0; x < n; ++x) {
      const float s = sp[x], c = cp[x], sn = snp[x];
      const int sat_obst = (s >= s_hi) | (s <= s_lo);
      const int hue_ok = all_hue | (defined & (s >= s_min));
      const float n2 = c * c + sn * sn;
      const float d = c * cm + sn * sm, d2 = d * d;
      const int neg = d < 0.0f;
      // cos = d / sqrt(n2) < near_lo (far), <= near_hi (near), as squares.
      const int far = (lo_pos & (neg | (d2 < lo2 * n2))) | ((1 - lo_pos) & neg & (d2 > lo2 * n2));
      const int near = (hi_pos & (neg | (d2 <= hi2 * n2))) | ((1 - hi_pos) & neg & (d2 >= hi2 * n2));
      const int clear = n2 > 1e-10f;
      const int by_hue = clear * (far + 2 * (near & (1 - far))) + 2 * (1 - clear);
      code[x] = static_cast<uchar>(2 * (1 - hue_ok) + hue_ok * (sat_obst + (1 - sat_obst) * by_hue));
    }
  }
};

// Eq. 4 with the open points: the per-pixel obstacle decision.
// With circular_hue a float pass (FastClassify) decides most pixels first, each as the
// rule would: the saturation tests against the float bounds that are exactly the double
// comparisons', and the hue test where the cosine, in float (error < 1e-6, also as the
// squares compared), lies clear of HueTest's margins (1e-5, widened by 2e-6). The others
// (hue undefined, a flat mean hue, a cosine near a margin) go through the rule itself, and
// every obstacle pixel through the shadow rule.
cv::Mat Classify(const Means& m, const FloorReference& f, const HsiSegmentationOptions& options, int* shadow_pixels,
                 int* hue_undefined_pixels) {
  const HsiSegmentationOptions o = WithFloorThresholds(options, f);
  cv::Mat obst(m.sat.size(), CV_8U, cv::Scalar(0));
  *shadow_pixels = 0;
  *hue_undefined_pixels = 0;
  const double ia = std::max(f.intensity_mean, 1e-6);
  const HueTest hue(f, o);
  MeanColourCursor colour(m.image, m.k);
  // The rule, before the shadow test; `undefined`: the hue was not used.
  auto rule = [&](int x, int y, double s, double i, bool* undefined) {
    const double G = std::abs(s - f.saturation_mean);
    const bool hue_ok = o.min_saturation_for_hue <= 0 || (f.hue_defined && s >= o.min_saturation_for_hue);
    bool is_obst = G >= o.saturation_threshold;
    if (!is_obst && hue_ok)
      is_obst = o.circular_hue ? hue.Far(m.c.at<float>(y, x), m.s.at<float>(y, x))
                               : hue.Exact(m.h.at<float>(y, x), false);
    *undefined = !hue_ok;
    if (!hue_ok && o.intensity_fallback && std::abs(i - ia) / ia >= o.intensity_threshold) is_obst = true;
    return is_obst;
  };
  auto shadow = [&](int x, int y, double i) {
    if (!o.shadow_handling) return false;
    const double ratio = i / ia;
    if (ratio < o.shadow_min_ratio || ratio > o.shadow_max_ratio) return false;
    const cv::Vec2f rg = Chroma(colour.At(x, y));
    const double dr = rg[0] - f.chroma[0], dg = rg[1] - f.chroma[1];
    return std::sqrt(dr * dr + dg * dg) <= o.shadow_chroma_tol;
  };
  FastClassify fast;
  if (o.circular_hue) {
    const double sa = f.saturation_mean, st = o.saturation_threshold;
    fast.s_hi = FloatEdge([&](float v) { return v >= sa && double{v} - sa >= st; }, static_cast<float>(sa + st), false);
    fast.s_lo = FloatEdge([&](float v) { return v <= sa && sa - double{v} >= st; }, static_cast<float>(sa - st), true);
    fast.all_hue = o.min_saturation_for_hue <= 0;
    fast.s_min = fast.all_hue ? 0.0f
                              : FloatEdge([&](float v) { return double{v} >= o.min_saturation_for_hue; },
                                          static_cast<float>(o.min_saturation_for_hue), false);
    fast.defined = f.hue_defined;
    const double cos_t = std::cos(Deg2Rad(o.hue_threshold));
    const float near_hi = static_cast<float>(cos_t + 1e-5 + 2e-6), near_lo = static_cast<float>(cos_t - 1e-5 - 2e-6);
    fast.lo2 = near_lo * near_lo, fast.hi2 = near_hi * near_hi;
    fast.lo_pos = near_lo >= 0, fast.hi_pos = near_hi >= 0;
    fast.cm = static_cast<float>(std::cos(Deg2Rad(f.hue_mean)));
    fast.sm = static_cast<float>(std::sin(Deg2Rad(f.hue_mean)));
  }
  std::vector<uchar> code(obst.cols, uchar{2});
  for (int y = 0; y < obst.rows; ++y) {
    const float* sp = m.sat.ptr<float>(y);
    const float* ip = m.i.ptr<float>(y);
    uchar* out = obst.ptr<uchar>(y);
    if (o.circular_hue) fast.Row(sp, m.c.ptr<float>(y), m.s.ptr<float>(y), code.data(), obst.cols);
    for (int x = 0; x < obst.cols; ++x) {
      if (code[x] == 0) continue;
      const double i = ip[x];
      bool is_obst = code[x] == 1;
      if (code[x] == 2) {
        bool undefined = false;
        is_obst = rule(x, y, sp[x], i, &undefined);
        *hue_undefined_pixels += undefined;
      }
      if (is_obst && shadow(x, y, i)) {
        is_obst = false;
        ++*shadow_pixels;
      }
      if (is_obst) out[x] = 255;
    }
  }
  return obst;
}

void Morphology(cv::Mat& mask, const HsiSegmentationOptions& o) {
  if (o.open_kernel > 1)
    cv::morphologyEx(mask, mask, cv::MORPH_OPEN,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(o.open_kernel, o.open_kernel)));
  if (o.close_kernel > 1)
    cv::morphologyEx(mask, mask, cv::MORPH_CLOSE,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(o.close_kernel, o.close_kernel)));
}

// Holes: background regions that do not reach the image's edge (4-connected), over the
// mask's bounding box (outside it all is background, reaching the edge).
void FillHoles(cv::Mat& mask) {
  const cv::Rect bb = cv::boundingRect(mask);
  if (bb.empty()) return;
  cv::Mat sub = mask(bb), padded;
  cv::copyMakeBorder(sub, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::floodFill(padded, cv::Point(0, 0), cv::Scalar(255));
  cv::Mat holes = ~padded(cv::Rect(1, 1, sub.cols, sub.rows));
  sub |= holes;
}

// Where the ray through pixel (u, v) meets the floor, in the floor frame; false when
// it does not (above the horizon).
bool PixelOnFloor(const StereoCalib& calib, double u, double v, Eigen::Vector3d* out) {
  if (!calib.floor_plane) return false;
  const cv::Vec4d& fp = *calib.floor_plane;
  Plane plane;
  plane.n = Eigen::Vector3d(fp[0], fp[1], fp[2]);
  plane.d = fp[3];
  const Eigen::Vector3d r((u - calib.cx()) / calib.f(), (v - calib.cy()) / calib.P1(1, 1), 1.0);
  const double nr = plane.n.dot(r);
  if (nr >= -1e-9) return false;
  const double t = -plane.d / nr;
  if (t <= 0) return false;
  *out = MakeFloorFrame(plane).FromCamera(t * r);
  return true;
}

// Pixel-accurate border: in a band inside the border, drop the pixels that eq. 4 calls
// floor on their own values (no neighbourhood mean), then keep the largest piece.
void RefineBoundary(const cv::Mat& bgr, const HsiPlanes& hsi, const FloorReference& floor,
                    const HsiSegmentationOptions& o, cv::Mat* full_mask) {
  // All of it happens within the mask's bounding box widened past the erosion's reach
  // (its corner on even coordinates): outside, the mask is empty and stays so.
  const cv::Rect image(0, 0, full_mask->cols, full_mask->rows);
  const cv::Rect mb = cv::boundingRect(*full_mask);
  if (mb.empty()) return;
  const int e = o.boundary_refine + 2;
  const cv::Rect area = EvenCorner(cv::Rect(mb.x - e, mb.y - e, mb.width + 2 * e, mb.height + 2 * e), image);
  cv::Mat mask = (*full_mask)(area).clone();
  cv::Mat inner;
  cv::erode(mask, inner, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)), cv::Point(-1, -1),
            o.boundary_refine);
  const cv::Mat band = mask & ~inner;
  // Only the band's pixels are classified, over its bounding box (a 1-pixel
  // neighbourhood reads no pixel around it).
  const cv::Rect box = cv::boundingRect(band);
  if (!box.empty()) {
    HsiSegmentationOptions single = o;
    single.neighbourhood = 1;
    const cv::Rect at = box + area.tl();
    const Means raw_means = NeighbourhoodMeans(bgr(at), hsi(at), single);
    int sh = 0, hu = 0;
    const cv::Mat raw = Classify(raw_means, floor, single, &sh, &hu);
    mask(box).setTo(0, band(box) & ~raw);
  }
  // Isolated specks left in the band go; the largest piece is the obstacle.
  cv::Mat labels, stats, cents;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, cents, 4, CV_32S);
  int best = 0, area_px = 0;
  for (int k = 1; k < n; ++k)
    if (stats.at<int>(k, cv::CC_STAT_AREA) > area_px) best = k, area_px = stats.at<int>(k, cv::CC_STAT_AREA);
  full_mask->setTo(0);
  if (best > 0) (*full_mask)(area).setTo(255, labels == best);
  if (o.fill_holes) FillHoles(*full_mask);
}

struct Component {
  int label = 0, area = 0;
  cv::Rect bbox;
};

// Eq. 4 over the image, clean-up, and the components of at least min_component_area:
// out->floor, the counts, components and candidates; the components and their labels.
// `all_boxes` (optional): every component's bounding box, by label (0 = the background).
std::vector<Component> SegmentCandidates(const cv::Mat& bgr, const HsiPlanes& hsi, const HsiSegmentationOptions& o,
                                         const FloorReference* reference, HsiSegmentationResult* result,
                                         cv::Mat* labels_out, std::vector<cv::Rect>* all_boxes = nullptr) {
  HsiSegmentationResult& out = *result;
  const Means m = NeighbourhoodMeans(bgr, hsi, o);
  out.floor = reference ? *reference : MeasureFloor(hsi, m, ReferencePatch(bgr.size(), o), o);
  cv::Mat obst = Classify(m, out.floor, o, &out.shadow_pixels, &out.hue_undefined_pixels);
  Morphology(obst, o);

  // Connected components, area filter, over the candidates' bounding box (its corner on
  // even coordinates, where the labelling's 2 x 2 blocks fall as over the whole image, so
  // the labels are the whole image's too).
  const cv::Rect image(0, 0, obst.cols, obst.rows);
  const cv::Rect nz = cv::boundingRect(obst);
  const cv::Rect area = nz.empty() ? cv::Rect() : EvenCorner(nz, image);
  cv::Mat& labels = *labels_out;
  labels = cv::Mat::zeros(obst.size(), CV_32S);
  cv::Mat stats, centroids, area_labels;
  const int n = area.empty() ? 1 : cv::connectedComponentsWithStats(obst(area), area_labels, stats, centroids, 8, CV_32S);
  if (!area.empty()) area_labels.copyTo(labels(area));
  auto box = [&](int k) {
    return cv::Rect(stats.at<int>(k, cv::CC_STAT_LEFT) + area.x, stats.at<int>(k, cv::CC_STAT_TOP) + area.y,
                    stats.at<int>(k, cv::CC_STAT_WIDTH), stats.at<int>(k, cv::CC_STAT_HEIGHT));
  };
  std::vector<Component> comps;
  std::vector<uchar> kept(n, 0);
  if (all_boxes) {
    all_boxes->assign(n, cv::Rect());
    for (int k = 1; k < n; ++k) (*all_boxes)[k] = box(k);
  }
  for (int k = 1; k < n; ++k) {
    const int px = stats.at<int>(k, cv::CC_STAT_AREA);
    if (px < o.min_component_area) continue;
    Component c;
    c.label = k;
    c.area = px;
    c.bbox = box(k);
    comps.push_back(c);
    kept[k] = 255;
  }
  out.candidates = cv::Mat::zeros(obst.size(), CV_8U);
  for (int y = area.y; y < area.br().y; ++y) {
    const int* l = labels.ptr<int>(y);
    uchar* c = out.candidates.ptr<uchar>(y);
    for (int x = area.x; x < area.br().x; ++x) c[x] = kept[l[x]];
  }
  out.components = static_cast<int>(comps.size());
  return comps;
}

}  // namespace

HsiSegmentationResult SegmentObstacle(const cv::Mat& bgr, const HsiSegmentationOptions& o, const StereoCalib* calib,
                                      const FloorReference* reference, const cv::Mat* overlapping) {
  if (overlapping) STEPOVER_CHECK(overlapping->type() == CV_8U && overlapping->size() == bgr.size());
  o.Check();
  StageTimer timer;
  HsiSegmentationResult out;
  const HsiPlanes hsi = ToHsiPlanes(bgr, o.circular_hue);
  cv::Mat labels;
  const std::vector<Component> comps = SegmentCandidates(bgr, hsi, o, reference, &out, &labels);

  // The obstacle: the component in the walking path nearest the robot. With a floor
  // plane, "nearest" is the forward distance of the component's lowest pixels on the
  // floor; without one, the lowest component in the image within the central columns.
  // With `overlapping`, the most pixels there first, then the nearest.
  int best = -1;
  double best_key = std::numeric_limits<double>::infinity();
  int best_overlap = 0;
  const bool floor_known = calib && calib->floor_plane;
  for (size_t ci = 0; ci < comps.size(); ++ci) {
    const Component& c = comps[ci];
    int overlap = 0;
    if (overlapping) {
      for (int y = c.bbox.y; y < c.bbox.y + c.bbox.height; ++y) {
        const int* l = labels.ptr<int>(y);
        const uchar* r = overlapping->ptr<uchar>(y);
        for (int x = c.bbox.x; x < c.bbox.x + c.bbox.width; ++x) overlap += l[x] == c.label && r[x];
      }
      if (overlap == 0 || overlap < best_overlap) continue;
    }
    double key = std::numeric_limits<double>::infinity();
    for (int x = c.bbox.x; x < c.bbox.x + c.bbox.width; ++x) {
      int lowest = -1;
      for (int y = c.bbox.y + c.bbox.height - 1; y >= c.bbox.y; --y)
        if (labels.at<int>(y, x) == c.label) {
          lowest = y;
          break;
        }
      if (lowest < 0) continue;
      if (floor_known) {
        Eigen::Vector3d p;
        if (PixelOnFloor(*calib, x, lowest + 0.5, &p) && std::abs(p.y()) <= o.path_half_width && p.x() > 0)
          key = std::min(key, p.x());
      } else {
        const double band = 0.5 * o.path_width_frac * bgr.cols;
        if (std::abs(x - 0.5 * (bgr.cols - 1)) <= band) key = std::min(key, -static_cast<double>(lowest));
      }
    }
    if (overlapping && overlap > best_overlap) {
      best_overlap = overlap;
      best_key = key;
      best = static_cast<int>(ci);
    } else if (key < best_key) {
      best_key = key;
      best = static_cast<int>(ci);
    }
  }
  out.mask = cv::Mat::zeros(bgr.size(), CV_8U);
  if (best < 0) {
    out.reason = comps.empty()  ? "segmentation: no region differs from the floor reference (eq. 4)"
                 : overlapping ? "segmentation: no region overlaps the one asked for"
                               : "segmentation: no obstacle region in the walking path";
  } else {
    const cv::Rect bb = comps[best].bbox;
    out.mask(bb).setTo(255, labels(bb) == comps[best].label);
    if (o.fill_holes) FillHoles(out.mask);
    if (o.boundary_refine > 0) RefineBoundary(bgr, hsi, out.floor, o, &out.mask);
    out.found = cv::countNonZero(out.mask) > 0;
  }
  out.mask_area = cv::countNonZero(out.mask);
  out.bbox = out.found ? cv::boundingRect(out.mask) : cv::Rect();
  // The paper sets the obstacle-free background to black.
  out.segmented = cv::Mat::zeros(bgr.size(), bgr.type());
  if (!out.bbox.empty()) bgr(out.bbox).copyTo(out.segmented(out.bbox), out.mask(out.bbox));
  out.ms = timer.ms();
  return out;
}

cv::Mat SweepMaskLeft(const cv::Mat& mask, int min_disparity, int max_disparity) {
  STEPOVER_CHECK(mask.type() == CV_8U && max_disparity >= min_disparity);
  cv::Mat out = cv::Mat::zeros(mask.size(), CV_8U);
  for (int y = 0; y < mask.rows; ++y) {
    const uchar* m = mask.ptr<uchar>(y);
    uchar* o = out.ptr<uchar>(y);
    // Runs of the mask row, each widened to the left by the disparity range.
    for (int x = 0; x < mask.cols; ++x) {
      if (!m[x]) continue;
      const int lo = std::max(0, x - max_disparity), hi = std::min(mask.cols - 1, x - min_disparity);
      for (int k = lo; k <= hi; ++k) o[k] = 255;
    }
  }
  return out;
}

namespace {

// The right image's choice (SegmentRightFromLeft) made over `area` of the image only: its
// candidates under the left's floor reference, and the one with the most pixels in the
// band (the left mask swept left by [0, max_disparity]), which lies in `area`. With
// `strict`, false where that choice could differ from the whole image's:
// - a component with pixels in the band reaches within `zone` px of an edge of `area`
//   that is not the image's. Farther in, a pixel's class, after the neighbourhood means
//   and the morphology (at most neighbourhood + open + close kernels' reach), is the whole
//   image's, so such components are the whole image's too; one that reaches the zone may
//   go on outside `area`;
// - two candidates tie for the most band pixels (the first of equals, in label order, is
//   a whole image's label order).
// On success r's mask, candidates (within `area`), counts and found are set.
bool ChooseRight(const cv::Mat& right_bgr, const HsiSegmentationResult& left, const HsiSegmentationOptions& o,
                 int max_disparity, const cv::Rect& area, bool strict, HsiSegmentationResult* r) {
  const int zone = o.neighbourhood + o.open_kernel + o.close_kernel + 4;
  const cv::Mat bgr = right_bgr(area);
  HsiSegmentationResult c;
  cv::Mat labels;
  std::vector<cv::Rect> boxes;
  const std::vector<Component> comps = SegmentCandidates(bgr, ToHsiPlanes(bgr, o.circular_hue), o, &left.floor, &c, &labels, &boxes);
  const cv::Mat band = SweepMaskLeft(left.mask(area), 0, max_disparity);
  std::vector<int> overlap(boxes.size(), 0);  // band pixels per label, every component
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const uchar* b = band.ptr<uchar>(y);
    for (int x = 0; x < labels.cols; ++x)
      if (b[x]) ++overlap[l[x]];
  }
  if (strict) {
    const cv::Rect image(0, 0, right_bgr.cols, right_bgr.rows);
    const int x0 = area.x > 0 ? zone : std::numeric_limits<int>::min();
    const int y0 = area.y > 0 ? zone : std::numeric_limits<int>::min();
    const int x1 = area.br().x < image.br().x ? area.width - zone : std::numeric_limits<int>::max();
    const int y1 = area.br().y < image.br().y ? area.height - zone : std::numeric_limits<int>::max();
    for (size_t k = 1; k < boxes.size(); ++k)
      if (overlap[k] > 0 && (boxes[k].x < x0 || boxes[k].y < y0 || boxes[k].br().x > x1 || boxes[k].br().y > y1))
        return false;
  }
  // The candidate with the most pixels in the band (the first of equals, in label order,
  // which is the components' scan order).
  int best = -1, best_overlap = 0;
  bool tie = false;
  for (const Component& k : comps) {
    if (overlap[k.label] > best_overlap) best = k.label, best_overlap = overlap[k.label], tie = false;
    else if (best > 0 && overlap[k.label] == best_overlap) tie = true;
  }
  if (strict && tie) return false;
  r->mask = cv::Mat::zeros(right_bgr.size(), CV_8U);
  r->candidates = cv::Mat::zeros(right_bgr.size(), CV_8U);
  c.candidates.copyTo(r->candidates(area));
  r->components = c.components;
  r->shadow_pixels = c.shadow_pixels;
  r->hue_undefined_pixels = c.hue_undefined_pixels;
  r->found = best > 0;
  if (r->found) {
    r->mask(area).setTo(255, labels == best);
    if (o.fill_holes) FillHoles(r->mask);
  }
  return true;
}

}  // namespace

bool HoldsFloorPatch(const HsiSegmentationResult& r, double max_fraction) {
  return r.found && !r.floor.patch.empty() && !r.mask.empty() &&
         cv::countNonZero(r.mask(r.floor.patch)) > max_fraction * r.floor.patch.area();
}

HsiSegmentationResult SegmentObstacleFreePatch(const cv::Mat& bgr, const HsiSegmentationOptions& options,
                                               const StereoCalib* calib, double max_fraction,
                                               HsiSegmentationResult* first, bool* moved) {
  if (moved) *moved = false;
  // The fixed thresholds first; the floor's spread (floor_spread_quantile) only when no
  // patch gives a mask that leaves it.
  HsiSegmentationOptions fixed = options;
  fixed.floor_spread_quantile = 0;
  HsiSegmentationResult r = SegmentObstacle(bgr, fixed, calib);
  if (max_fraction <= 0 || !HoldsFloorPatch(r, max_fraction)) return r;
  const cv::Rect p = r.floor.patch;
  // The bottom-left and bottom-right patches of `base`, after `base`'s own when asked.
  std::vector<HsiSegmentationOptions> tries;
  auto add = [&](const HsiSegmentationOptions& base, bool own_patch) {
    if (own_patch) tries.push_back(base);
    for (const int x : {0, bgr.cols - p.width}) {
      HsiSegmentationOptions o = base;
      o.patch_x = x, o.patch_y = p.y, o.patch_width = p.width, o.patch_height = p.height;
      tries.push_back(o);
    }
  };
  add(fixed, false);
  if (options.floor_spread_quantile > 0) add(options, true);
  for (const HsiSegmentationOptions& o : tries) {
    HsiSegmentationResult alt = SegmentObstacle(bgr, o, calib);
    if (alt.found && !HoldsFloorPatch(alt, max_fraction)) {
      if (first) *first = std::move(r);
      if (moved) *moved = true;
      return alt;
    }
  }
  return r;
}

HsiSegmentationResult SegmentRightFromLeft(const cv::Mat& right_bgr, const HsiSegmentationResult& left,
                                           const HsiSegmentationOptions& o, double max_disparity, bool whole_image) {
  o.Check();
  StageTimer timer;
  // The right image's candidates under the left's floor reference (SegmentObstacle's
  // choice of one component is not needed: the left mask's band chooses).
  HsiSegmentationResult r;
  r.floor = left.floor;
  r.mask = cv::Mat::zeros(right_bgr.size(), CV_8U);
  r.found = false;
  const int max_d = std::max(1, static_cast<int>(std::ceil(max_disparity)));
  const cv::Rect image(0, 0, right_bgr.cols, right_bgr.rows);
  const cv::Rect lb = left.found ? cv::boundingRect(left.mask) : cv::Rect();
  if (!lb.empty()) {
    // First over the band's bounding box widened by a margin (its corner on even
    // coordinates), the whole image where that choice could differ from the whole image's.
    constexpr int kMargin = 40;
    const cv::Rect area = EvenCorner(
        cv::Rect(cv::Point(lb.x - max_d - kMargin, lb.y - kMargin), cv::Point(lb.br().x + kMargin, lb.br().y + kMargin)),
        image);
    if (whole_image || area == image || !ChooseRight(right_bgr, left, o, max_d, area, true, &r))
      ChooseRight(right_bgr, left, o, max_d, image, false, &r);
  }
  r.reason = r.found ? "" : "segmentation: no obstacle region in the right image";
  r.mask_area = cv::countNonZero(r.mask);
  r.bbox = r.found ? cv::boundingRect(r.mask) : cv::Rect();
  r.segmented = cv::Mat::zeros(right_bgr.size(), right_bgr.type());
  if (!r.bbox.empty()) right_bgr(r.bbox).copyTo(r.segmented(r.bbox), r.mask(r.bbox));
  r.ms = timer.ms();
  return r;
}

}  // namespace stepover::pipeline
