#include "pipeline/stereo/sgbm_disparity.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>
#include <limits>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/error.h"
#include "core/stage_timer.h"
#include "core/stats.h"
#include "pipeline/stereo/subpixel.h"
#include "pipeline/stereo/zncc.h"

namespace stepover::pipeline {

void SgbmOptions::Check() const {
  STEPOVER_CHECK_GT(num_disparities, 0);
  STEPOVER_CHECK_EQ(num_disparities % 16, 0);
  STEPOVER_CHECK_GE(block_size, 1);
  STEPOVER_CHECK_EQ(block_size % 2, 1);
  STEPOVER_CHECK_LE(block_size, 11);
  STEPOVER_CHECK_GT(p1_factor, 0);
  STEPOVER_CHECK_GT(p2_factor, p1_factor);
  STEPOVER_CHECK_GE(uniqueness_ratio, 0);
  STEPOVER_CHECK_LT(uniqueness_ratio, 100);
  STEPOVER_CHECK_GE(speckle_window, 0);
  STEPOVER_CHECK_GE(speckle_range, 0);
  STEPOVER_CHECK_GT(pre_filter_cap, 0);
  STEPOVER_CHECK_MSG(mode == "sgbm" || mode == "hh" || mode == "3way", "mode = \"" + mode + "\"");
  STEPOVER_CHECK_GE(lr_tolerance, 0);
  STEPOVER_CHECK_GE(edge_erode, 0);
  STEPOVER_CHECK_GT(edge_jump, 0);
  STEPOVER_CHECK_GE(min_texture, 0);
  STEPOVER_CHECK_GE(refine_radius, 0);
  STEPOVER_CHECK_GE(refine_search, 0);
  STEPOVER_CHECK_LE(refine_search, kMaxRefineSearch);
  STEPOVER_CHECK_GE(refine_lk_iterations, 0);
  STEPOVER_CHECK_GT(refine_min_zncc, -1);
  STEPOVER_CHECK_LT(refine_min_zncc, 1);
  STEPOVER_CHECK_GE(refine_min_std, 0);
  STEPOVER_CHECK_GE(band_rows, 0);
  STEPOVER_CHECK_GE(band_overlap, 0);
  STEPOVER_CHECK_GE(band_margin, 0);
  STEPOVER_CHECK_GE(band_low_quantile, 0);
  STEPOVER_CHECK_LE(band_low_quantile, band_high_quantile);
  STEPOVER_CHECK_LE(band_high_quantile, 1);
}

nlohmann::json SgbmResult::Figures() const {
  return {{"roi", {roi.x, roi.y, roi.width, roi.height}}, {"roi_pixels", roi_pixels}, {"valid", valid},
          {"lr_rejected", lr_rejected}, {"edge_rejected", edge_rejected},
          {"texture_rejected", texture_rejected}, {"refined", refined}, {"refine_rejected", refine_rejected},
          {"mean_refine_shift", mean_refine_shift},
          {"ms_left", left_ms}, {"ms_right", right_ms}, {"ms_refine", refine_ms}, {"ms_coarse", coarse_ms},
          {"bands", bands}, {"mean_searched", mean_searched},
          {"ms_other", ms - left_ms - right_ms - refine_ms - coarse_ms}};
}

namespace {

cv::Mat ToGray(const cv::Mat& img) {
  STEPOVER_CHECK(img.depth() == CV_8U);
  if (img.channels() == 1) return img;
  cv::Mat g;
  cv::cvtColor(img, g, img.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return g;
}

cv::Ptr<cv::StereoSGBM> MakeSgbm(const SgbmOptions& o) {
  const int mode = o.mode == "hh" ? cv::StereoSGBM::MODE_HH
                   : o.mode == "3way" ? cv::StereoSGBM::MODE_SGBM_3WAY
                                      : cv::StereoSGBM::MODE_SGBM;
  const int area = o.block_size * o.block_size;
  // disp12MaxDiff = -1: the consistency check below is our own, on both full maps
  // (OpenCV's own check, from the left pass's costs, would save the right pass; on the
  // broad tune half it made 33 pairs worse by > 3 mm and 20 better).
  return cv::StereoSGBM::create(o.min_disparity, o.num_disparities, o.block_size, o.p1_factor * area,
                                o.p2_factor * area, -1, o.pre_filter_cap, o.uniqueness_ratio, o.speckle_window,
                                o.speckle_range, mode);
}

// The refinement's window statistics, exact: the grey levels are integers, so every
// window sum (of levels, squares and left x right products) is an integer that double
// holds exactly, whichever way it is summed. Sums of levels and squares come from
// integral images in O(1) per window; the products at the 2 s + 3 disparities of a pixel
// in one pass over its window, in integers.
struct WindowSums {
  // Integral images, one row and column larger, in double: exact below 2^53, where an
  // int sum would overflow past 8 Mpx.
  cv::Mat sum, sq;
  int r = 0;
  WindowSums(const cv::Mat& grey8, int radius) : r(radius) { cv::integral(grey8, sum, sq, CV_64F, CV_64F); }
  static double Box(const cv::Mat& I, int x, int y, int r) {
    const double* top = I.ptr<double>(y - r);
    const double* bottom = I.ptr<double>(y + r + 1);
    return bottom[x + r + 1] - top[x + r + 1] - bottom[x - r] + top[x - r];
  }
  double Sum(int x, int y) const { return Box(sum, x, y, r); }
  double SumSq(int x, int y) const { return Box(sq, x, y, r); }
};

// Sub-pixel matching along a row, on the 8-bit grey images (every window sum an integer).
class RefineMatcher {
 public:
  RefineMatcher(const cv::Mat& L8, const cv::Mat& R8, int r) : L8_(L8), R8_(R8), r_(r), wl_(L8, r), wr_(R8, r) {}

  // The standard deviation of the left window's grey levels.
  double StdLeft(int x, int y) const {
    double mean;
    return std::sqrt(std::max(0.0, LeftVariance(x, y, &mean)));
  }

  // ZNCC between the left window at (x, y) and the right windows at x - d, y for the
  // integer d = lo .. lo + count - 1 (zncc.h's Zncc on the window sums; -1 where a
  // window is flat: with 8-bit grey levels a window's centred sum of squares is either
  // exactly 0 or at least 1/n, so the kernel's flat test, on the product of the two,
  // refuses exactly the windows where either one is 0). Every window must lie inside its
  // image (the caller checks).
  void ZnccRange(int x, int y, int lo, int count, double* out) const {
    int cross[2 * SgbmOptions::kMaxRefineSearch + 3] = {};
#if defined(__SSE2__)
    if (r_ == 4) {
      CrossSums9(x, y, lo, count, cross);
    } else
#endif
    for (int dy = -r_; dy <= r_; ++dy) {
      const uchar* a = L8_.ptr<uchar>(y + dy) + x;
      const uchar* b = R8_.ptr<uchar>(y + dy) + x - lo;
      for (int k = 0; k < count; ++k) {
        const uchar* bk = b - k;
        int acc = 0;
        for (int dx = -r_; dx <= r_; ++dx) acc += a[dx] * bk[dx];
        cross[k] += acc;
      }
    }
    const double n = (2 * r_ + 1) * (2 * r_ + 1);
    ZnccSums s;
    s.l = wl_.Sum(x, y), s.ll = wl_.SumSq(x, y);
    for (int k = 0; k < count; ++k) {
      const int xr = x - (lo + k);
      s.r = wr_.Sum(xr, y), s.rr = wr_.SumSq(xr, y), s.lr = cross[k];
      out[k] = Zncc(s, n, -1);
    }
  }

#if defined(__SSE2__)
  // The products of ZnccRange for a 9 x 9 window (radius 4, the default), in SSE2 integer
  // arithmetic: the same integers, so the same scores. Per window row, the first 8 of the
  // left window's levels (16-bit) against the right window's at each disparity, 4 products
  // summed per lane (pmaddwd); the ninth column in scalar. Every load of 8 bytes starts at
  // a window's first column and stays inside it.
  void CrossSums9(int x, int y, int lo, int count, int* cross) const {
    const __m128i zero = _mm_setzero_si128();
    __m128i acc[2 * SgbmOptions::kMaxRefineSearch + 3];
    for (int k = 0; k < count; ++k) acc[k] = zero;
    for (int dy = -4; dy <= 4; ++dy) {
      const uchar* a = L8_.ptr<uchar>(y + dy) + x - 4;
      const uchar* b = R8_.ptr<uchar>(y + dy) + x - lo - 4;
      const __m128i av = _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(a)), zero);
      const int a8 = a[8];
      for (int k = 0; k < count; ++k) {
        const uchar* bk = b - k;
        const __m128i bv = _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(bk)), zero);
        acc[k] = _mm_add_epi32(acc[k], _mm_madd_epi16(av, bv));
        cross[k] += a8 * bk[8];
      }
    }
    for (int k = 0; k < count; ++k) {
      alignas(16) int lanes[4];
      _mm_store_si128(reinterpret_cast<__m128i*>(lanes), acc[k]);
      cross[k] += lanes[0] + lanes[1] + lanes[2] + lanes[3];
    }
  }
#endif

  // Gauss-Newton on sum (l~ - r~(d))^2 with r~ the right window sampled at x - d
  // (linear interpolation along the row), both normalised to zero mean, unit contrast.
  // With J = -g / s_r the step is sum(J e) / sum(J^2) = (sum g (r - m_r) - s_r sum g l~)
  // / sum g^2: no division per sample. Every sample of an iteration shares one
  // interpolation weight t (the shift is the same along the window), so with a the right
  // level at the sample's integer position and g = b - a its forward difference
  // (r = a + t g), every sum an iteration needs is a polynomial in t of the window sums
  // of a, a^2, g, g^2, a g and g L over the integer shift: integers, summed exactly once
  // per shift (iterations rarely leave it), in O(1) per iteration after that.
  bool LucasKanade(int x, int y, double* d, int iterations) const {
    const int r = r_;
    const double n = (2 * r + 1) * (2 * r + 1);
    double ml;
    const double var_l = LeftVariance(x, y, &ml);
    if (!(var_l > 1e-18)) return false;
    const double sl = std::sqrt(var_l);
    int cached = std::numeric_limits<int>::min();
    int64_t A = 0, AA = 0, G = 0, GG = 0, AG = 0, GL = 0;
    for (int it = 0; it < iterations; ++it) {
      const double shift = std::floor(-*d);
      const double t = -*d - shift;
      const int ib = static_cast<int>(shift);
      if (x - r + ib < 0 || x + r + ib + 1 >= R8_.cols) return false;
      if (ib != cached) {
        // Per window row in int (at most (2r + 1) 255^2 each), over the rows in int64_t:
        // exact for any radius.
        A = AA = G = GG = AG = GL = 0;
        for (int dy = -r; dy <= r; ++dy) {
          const uchar* rp = R8_.ptr<uchar>(y + dy) + x + ib - r;
          const uchar* lp = L8_.ptr<uchar>(y + dy) + x - r;
          int sa = 0, saa = 0, sg = 0, sgg = 0, sag = 0, sgl = 0;
          for (int k = 0; k <= 2 * r; ++k) {
            const int av = rp[k], gv = rp[k + 1] - rp[k], lv = lp[k];
            sa += av, saa += av * av, sg += gv, sgg += gv * gv, sag += av * gv, sgl += gv * lv;
          }
          A += sa, AA += saa, G += sg, GG += sgg, AG += sag, GL += sgl;
        }
        cached = ib;
      }
      const double mr = (A + t * G) / n;
      const double srr = (AA + 2 * t * AG + t * t * GG) / n - mr * mr;  // the window's variance
      const double sr = std::sqrt(std::max(0.0, srr));
      const double gg = static_cast<double>(GG);
      const double grv = AG + t * GG - mr * G;      // sum g (r - m_r)
      const double gl = (GL - ml * G) / sl;         // sum g l~
      if (sr <= 1e-9 || gg <= 1e-12 * sr * sr) return false;
      const double step = (grv - sr * gl) / gg;
      *d += std::clamp(step, -0.5, 0.5);
      if (std::abs(step) < 1e-3) break;
    }
    return true;
  }

 private:
  // The left window's variance and (in *mean) mean, from the exact integral sums.
  double LeftVariance(int x, int y, double* mean) const {
    const double n = (2 * r_ + 1) * (2 * r_ + 1);
    *mean = wl_.Sum(x, y) / n;
    return wl_.SumSq(x, y) / n - *mean * *mean;
  }

  const cv::Mat &L8_, &R8_;
  int r_;
  WindowSums wl_, wr_;
};

// The left view's disparity (1/16 px) over `inner` of the padded pair, and the right
// view's when lr (the mirrored pair matched with the roles swapped).
void MatchBoth(const cv::Mat& pl, const cv::Mat& pr, const cv::Rect& inner, bool lr, cv::StereoSGBM* sgbm,
               cv::Mat* d16l, cv::Mat* d16r, double* left_ms, double* right_ms) {
  StageTimer step;
  cv::Mat d16l_pad;
  sgbm->compute(pl, pr, d16l_pad);
  *left_ms += step.ms();
  *d16l = d16l_pad(inner);
  if (lr) {
    step = StageTimer();
    cv::Mat fl, fr, d16rf, d16r_pad;
    cv::flip(pr, fr, 1);
    cv::flip(pl, fl, 1);
    sgbm->compute(fr, fl, d16rf);
    cv::flip(d16rf, d16r_pad, 1);
    *d16r = d16r_pad(inner);
    *right_ms += step.ms();
  }
}

// Coarse-to-fine (SgbmOptions::band_rows): the strip's rows in bands, each matched over
// the range the half-resolution pass saw there. cl, cr: the strip (pad_left, pad_right:
// it reaches the image's side there); roi_cols: the ROI's columns in the strip. Outputs as
// MatchBoth's, with the whole range's invalid value.
void MatchBanded(const cv::Mat& cl, const cv::Mat& cr, bool pad_left, bool pad_right, const cv::Range& roi_cols,
                 const SgbmOptions& o, SgbmResult* res, cv::Mat* d16l, cv::Mat* d16r) {
  const int dmin = o.min_disparity, dmax = o.min_disparity + o.num_disparities;
  const short invalid16 = static_cast<short>((dmin - 1) * 16);
  const int h = cl.rows, w = cl.cols;
  // The coarse pass: half resolution, left view, SGBM_3WAY, its strip padded by its own
  // range where the strip reaches a side (OpenCV leaves min + num columns unmatched).
  StageTimer step;
  SgbmOptions co = o;
  co.mode = "3way";
  co.min_disparity = dmin >= 0 ? dmin / 2 : (dmin - 1) / 2;
  co.num_disparities = std::max(16, (dmax - dmin + 31) / 32 * 16);
  co.speckle_window = o.speckle_window / 4;
  const int cpad = std::max(0, co.min_disparity + co.num_disparities);
  const int cpl = pad_left ? cpad : 0, cpr = pad_right ? cpad : 0;
  cv::Mat hl, hr, d16c;
  cv::pyrDown(cl, hl);
  cv::pyrDown(cr, hr);
  cv::copyMakeBorder(hl, hl, 0, 0, cpl, cpr, cv::BORDER_REPLICATE);
  cv::copyMakeBorder(hr, hr, 0, 0, cpl, cpr, cv::BORDER_REPLICATE);
  MakeSgbm(co)->compute(hl, hr, d16c);
  res->coarse_ms = step.ms();
  const short cinvalid = static_cast<short>((co.min_disparity - 1) * 16);
  const int cx0 = cpl + roi_cols.start / 2, cx1 = std::min(d16c.cols, cpl + (roi_cols.end + 1) / 2);

  *d16l = cv::Mat(h, w, CV_16S, cv::Scalar(invalid16));
  if (o.lr_check) *d16r = cv::Mat(h, w, CV_16S, cv::Scalar(invalid16));
  // MODE_SGBM and MODE_SGBM_3WAY aggregate along paths from above and along the row;
  // MODE_HH from below too. The window (and the pre-filter) reach a few rows either way.
  const int below = std::max(o.block_size / 2 + 2, o.mode == "hh" ? o.band_overlap : 0);
  // The bands' passes leave the speckle filter to the assembled maps (a band would cut
  // the blobs that cross its edges).
  SgbmOptions bo = o;
  bo.speckle_window = 0;
  auto sgbm = MakeSgbm(bo);
  double searched = 0;
  std::vector<float> v;
  for (int y0 = 0; y0 < h; y0 += o.band_rows) {
    const int y1 = std::min(h, y0 + o.band_rows);
    const int c0 = std::max(0, y0 - o.band_overlap), c1 = std::min(h, y1 + below);
    // The range: the coarse disparities of the band and its context rows, in the ROI.
    v.clear();
    for (int yc = c0 / 2; yc < std::min(d16c.rows, (c1 + 1) / 2); ++yc) {
      const short* p = d16c.ptr<short>(yc);
      // A match in the padding is to a column the right camera does not see (the padding
      // repeats the edge pixels: the coarse pass has no left-right check to drop it).
      for (int xc = cx0; xc < cx1; ++xc)
        if (p[xc] > cinvalid && p[xc] > 0 && (!pad_left || p[xc] <= 16 * (xc - cpl)))
          v.push_back(p[xc] / 8.0f);  // full-resolution px
    }
    int lo = dmin, num = o.num_disparities;
    if (!v.empty()) {
      const float low = QuantileNearestInPlace(&v, o.band_low_quantile);
      const float high = QuantileNearestInPlace(&v, o.band_high_quantile);
      const int hi = std::min(dmax, static_cast<int>(std::ceil(high)) + o.band_margin);
      lo = std::max(dmin, static_cast<int>(std::floor(low)) - o.band_margin);
      num = std::max(16, (hi - lo + 15) / 16 * 16);
      if (lo + num > dmax) lo = std::max(dmin, dmax - num);
      num = std::min(num, dmax - lo);
    }
    searched += double(num) * (y1 - y0);
    ++res->bands;
    const int hi = lo + num;
    const int padl = pad_left ? hi : 0, padr = pad_right ? hi : 0;
    // The band's rows of the strip, padded by the band's own range where it reaches a side.
    const cv::Rect src(0, c0, w, c1 - c0);
    cv::Mat bl, br;
    cv::copyMakeBorder(cl(src), bl, 0, 0, padl, padr, cv::BORDER_REPLICATE);
    cv::copyMakeBorder(cr(src), br, 0, 0, padl, padr, cv::BORDER_REPLICATE);
    sgbm->setMinDisparity(lo);
    sgbm->setNumDisparities(num);
    cv::Mat bdl, bdr;
    MatchBoth(bl, br, cv::Rect(padl, 0, w, c1 - c0), o.lr_check, sgbm.get(), &bdl, &bdr, &res->left_ms,
              &res->right_ms);
    // Invalid, and a band's end disparity where the whole range goes on past it: there the
    // range cut a match off, and both views, cut alike, could agree on the wrong one.
    const short low16 = lo > dmin ? static_cast<short>(lo * 16) : static_cast<short>((lo - 1) * 16);
    const short high16 = hi < dmax ? static_cast<short>((hi - 1) * 16) : std::numeric_limits<short>::max();
    auto keep = [&](short d) { return d > low16 && d < high16 ? d : invalid16; };
    for (int y = y0; y < y1; ++y) {
      const short* a = bdl.ptr<short>(y - c0);
      short* out = d16l->ptr<short>(y);
      for (int x = 0; x < w; ++x) out[x] = keep(a[x]);
      if (o.lr_check) {
        const short* b = bdr.ptr<short>(y - c0);
        short* outr = d16r->ptr<short>(y);
        for (int x = 0; x < w; ++x) outr[x] = keep(b[x]);
      }
    }
  }
  if (o.speckle_window > 0) {
    cv::filterSpeckles(*d16l, invalid16, o.speckle_window, 16 * o.speckle_range);
    if (o.lr_check) cv::filterSpeckles(*d16r, invalid16, o.speckle_window, 16 * o.speckle_range);
  }
  res->mean_searched = searched / h;
}

}  // namespace

SgbmResult ComputeSgbmDisparity(const cv::Mat& left, const cv::Mat& right, const cv::Mat& roi_mask,
                                const SgbmOptions& options) {
  options.Check();
  StageTimer timer;
  STEPOVER_CHECK(left.size() == right.size());
  const cv::Mat gl = ToGray(left), gr = ToGray(right);
  const int W = gl.cols, H = gl.rows;
  constexpr float kInf = std::numeric_limits<float>::infinity();

  SgbmResult res;
  res.disparity = cv::Mat(H, W, CV_32F, cv::Scalar(kInf));
  cv::Mat mask = roi_mask.empty() ? cv::Mat(H, W, CV_8U, cv::Scalar(255)) : (roi_mask != 0);
  STEPOVER_CHECK(mask.size() == gl.size());
  res.roi_pixels = cv::countNonZero(mask);
  if (res.roi_pixels == 0) {
    res.ms = timer.ms();
    return res;
  }
  res.roi = cv::boundingRect(mask);

  // The strip that is matched: the ROI's rows, its columns widened on both sides by the
  // search range (left: the right-image pixels the left ROI can match; right: the
  // right-view pass needs the same range to the other side for the LR check).
  const int dmin = options.min_disparity, dmax = options.min_disparity + options.num_disparities;
  const int x0 = std::max(0, res.roi.x - dmax), x1 = std::min(W, res.roi.x + res.roi.width + dmax);
  const cv::Rect strip(x0, res.roi.y, x1 - x0, res.roi.height);
  const cv::Mat cl = gl(strip), cr = gr(strip);

  // OpenCV leaves the first min_disparity + num_disparities columns of its output
  // invalid: where the strip reaches the image's side, pad it by the search range
  // (edge pixels repeated) so every column of the image is matched. A pixel whose match
  // would lie in the padding is not seen by the other camera; the left-right check and
  // the uniqueness test drop it. (Each pass needs the padding on one side only, but
  // SGBM's right-to-left path runs through the other side's: dropping it moves results,
  // 9 tune pairs worse by > 3 mm and 5 better, for 15 % of the two passes.) The bands pad
  // each band by its own range (MatchBanded).
  const short invalid16 = static_cast<short>((dmin - 1) * 16);
  cv::Mat d16l, d16r;
  if (options.band_rows <= 0) {
    const int pad_l = x0 == 0 ? dmax : 0, pad_r = x1 == W ? dmax : 0;
    cv::Mat pl, pr;
    cv::copyMakeBorder(cl, pl, 0, 0, pad_l, pad_r, cv::BORDER_REPLICATE);
    cv::copyMakeBorder(cr, pr, 0, 0, pad_l, pad_r, cv::BORDER_REPLICATE);
    const cv::Rect inner(pad_l, 0, strip.width, strip.height);
    auto sgbm = MakeSgbm(options);
    MatchBoth(pl, pr, inner, options.lr_check, sgbm.get(), &d16l, &d16r, &res.left_ms, &res.right_ms);
    res.mean_searched = options.num_disparities;
  } else {
    const cv::Range roi_cols(res.roi.x - x0, res.roi.x + res.roi.width - x0);
    MatchBanded(cl, cr, x0 == 0, x1 == W, roi_cols, options, &res, &d16l, &d16r);
  }

  // Local grey-level standard deviation over the matching window (textureless test).
  cv::Mat texture;
  if (options.min_texture > 0) {
    cv::Mat f, mean, sq;
    cl.convertTo(f, CV_32F);
    const cv::Size win(options.block_size, options.block_size);
    cv::boxFilter(f, mean, CV_32F, win);
    cv::boxFilter(f.mul(f), sq, CV_32F, win);
    texture = sq - mean.mul(mean);
  }
  const float min_var = static_cast<float>(options.min_texture * options.min_texture);

  // Valid, consistent disparities (float px, sub-pixel from SGBM's 1/16 px output).
  cv::Mat disp(strip.size(), CV_32F, cv::Scalar(kInf));
  for (int y = 0; y < strip.height; ++y) {
    const short* dl = d16l.ptr<short>(y);
    const short* dr = options.lr_check ? d16r.ptr<short>(y) : nullptr;
    const uchar* m = mask.ptr<uchar>(y + strip.y) + strip.x;
    float* out = disp.ptr<float>(y);
    for (int x = 0; x < strip.width; ++x) {
      if (!m[x] || dl[x] <= invalid16) continue;
      const float d = dl[x] / 16.0f;
      if (d <= 0) continue;
      if (!texture.empty() && texture.at<float>(y, x) < min_var) {
        ++res.texture_rejected;
        continue;
      }
      if (dr) {
        const int xr = static_cast<int>(std::lround(x - d));
        if (xr < 0 || xr >= strip.width || dr[xr] <= invalid16 ||
            std::abs(dr[xr] / 16.0f - d) > options.lr_tolerance) {
          ++res.lr_rejected;
          continue;
        }
      }
      out[x] = d;
    }
  }

  // Sub-pixel refinement on the grey images (see SgbmOptions::refine_radius).
  if (options.refine_radius > 0) {
    StageTimer step;
    const RefineMatcher mt(cl, cr, options.refine_radius);
    const int r = options.refine_radius, s = options.refine_search;
    double shift_sum = 0;
    for (int y = 0; y < strip.height; ++y) {
      float* out = disp.ptr<float>(y);
      for (int x = 0; x < strip.width; ++x) {
        const float d0 = out[x];
        if (!std::isfinite(d0)) continue;
        const int di = static_cast<int>(std::lround(d0));
        bool ok = y - r >= 0 && y + r < strip.height && x - r >= 0 && x + r < strip.width &&
                  x - r - (di + s + 1) >= 0 && x + r - (di - s - 1) < strip.width;
        ok = ok && mt.StdLeft(x, y) >= options.refine_min_std;
        double best = -2, zm = 0, zp = 0;
        int bd = di;
        if (ok) {
          double z[2 * SgbmOptions::kMaxRefineSearch + 3];  // Check() bounds s
          const int n = 2 * s + 3;  // di - s - 1 .. di + s + 1
          // The searched disparities first; an outer one only where the best is next to
          // it and good enough to keep (the peak test needs its neighbours).
          mt.ZnccRange(x, y, di - s, n - 2, z + 1);
          int kb = 0;
          for (int k = 1; k + 1 < n; ++k)
            if (z[k] > best) best = z[k], kb = k;
          ok = best >= options.refine_min_zncc;
          if (ok && kb == 1) mt.ZnccRange(x, y, di - s - 1, 1, z);
          if (ok && kb == n - 2) mt.ZnccRange(x, y, di + s + 1, 1, z + n - 1);
          if (ok) {
            bd = di - s - 1 + kb, zm = z[kb - 1], zp = z[kb + 1];
            ok = best >= zm && best >= zp;
          }
        }
        double d = bd;
        if (ok) {
          if (const auto off = ParabolaPeakOffset(zm, best, zp, 0.0)) d += *off;
          ok = mt.LucasKanade(x, y, &d, options.refine_lk_iterations) && std::abs(d - bd) <= 1.0;
        }
        if (!ok || d <= 0) {
          out[x] = kInf;
          ++res.refine_rejected;
          continue;
        }
        shift_sum += std::abs(d - d0);
        out[x] = static_cast<float>(d);
        ++res.refined;
      }
    }
    res.mean_refine_shift = res.refined ? shift_sum / res.refined : 0;
    res.refine_ms = step.ms();
  }

  // Drop pixels next to disparity jumps: their windows straddle two surfaces.
  if (options.edge_erode > 0) {
    cv::Mat jump(strip.size(), CV_8U, cv::Scalar(0));
    for (int y = 0; y < strip.height; ++y) {
      for (int x = 0; x < strip.width; ++x) {
        const float d = disp.at<float>(y, x);
        if (!std::isfinite(d)) continue;
        const float dx = x + 1 < strip.width ? disp.at<float>(y, x + 1) : d;
        const float dy = y + 1 < strip.height ? disp.at<float>(y + 1, x) : d;
        if ((std::isfinite(dx) && std::abs(dx - d) > options.edge_jump) ||
            (std::isfinite(dy) && std::abs(dy - d) > options.edge_jump)) {
          jump.at<uchar>(y, x) = 255;
          if (x + 1 < strip.width) jump.at<uchar>(y, x + 1) = 255;
          if (y + 1 < strip.height) jump.at<uchar>(y + 1, x) = 255;
        }
      }
    }
    if (options.edge_erode > 1) {
      const int k = 2 * (options.edge_erode - 1) + 1;
      cv::dilate(jump, jump, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)));
    }
    for (int y = 0; y < strip.height; ++y)
      for (int x = 0; x < strip.width; ++x)
        if (jump.at<uchar>(y, x) && std::isfinite(disp.at<float>(y, x))) {
          disp.at<float>(y, x) = kInf;
          ++res.edge_rejected;
        }
  }

  disp.copyTo(res.disparity(strip));
  for (int y = 0; y < H; ++y) {
    const float* p = res.disparity.ptr<float>(y);
    for (int x = 0; x < W; ++x) res.valid += std::isfinite(p[x]) ? 1 : 0;
  }
  res.ms = timer.ms();
  return res;
}

}  // namespace stepover::pipeline
