#include "pipeline/paper/sparse_matching.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <set>
#include <utility>

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/stage_timer.h"
#include "pipeline/stereo/subpixel.h"
#include "pipeline/stereo/zncc.h"

namespace stepover::pipeline {

void SparseMatchingOptions::Check() const {
  STEPOVER_CHECK_GE(max_features, 0);
  STEPOVER_CHECK_GE(octave_layers, 1);
  STEPOVER_CHECK_GE(crop_margin, 0);
  STEPOVER_CHECK_GT(contrast_threshold, 0);
  STEPOVER_CHECK_GT(edge_threshold, 0);
  STEPOVER_CHECK_GT(sigma, 0);
  STEPOVER_CHECK_GT(ratio, 0);
  STEPOVER_CHECK_LE(ratio, 1);
  STEPOVER_CHECK_GE(row_tolerance, 0);
  STEPOVER_CHECK_GE(max_disparity, min_disparity);
  STEPOVER_CHECK_GE(refine_min_mask_fraction, 0);
  STEPOVER_CHECK_LE(refine_min_mask_fraction, 1);
  STEPOVER_CHECK_GE(refine_radius, 0);
  STEPOVER_CHECK_GE(refine_search, 1);
  STEPOVER_CHECK_GT(refine_min_zncc, -1);
  STEPOVER_CHECK_LT(refine_min_zncc, 1);
  STEPOVER_CHECK_GT(ransac_threshold, 0);
  STEPOVER_CHECK_GT(ransac_confidence, 0);
  STEPOVER_CHECK_LT(ransac_confidence, 1);
  STEPOVER_CHECK_GT(ransac_max_iters, 0);
  STEPOVER_CHECK_GE(ransac_min_matches, 0);
}

nlohmann::json SparseMatchingResult::Figures() const {
  return {{"keypoints_left", keypoints_left.size()}, {"keypoints_right", keypoints_right.size()},
          {"keypoints", keypoints_left.size() + keypoints_right.size()},
          {"matches", putative.size()},           {"row_consistent", row_consistent.size()},
          {"ransac_inliers", ransac_inliers.size()}, {"inliers", inliers.size()},
          {"refine_rejected", refine_rejected},   {"detect_ms", detect_ms},
          {"match_ms", match_ms},                 {"ransac_ms", ransac_ms},
          {"refine_ms", refine_ms}};
}

namespace {
cv::Mat Grey(const cv::Mat& img) {
  if (img.channels() == 1) return img;
  cv::Mat g;
  cv::cvtColor(img, g, img.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return g;
}
// The refinement's grey images, CV_32F: luma computed in floating point from a colour
// input (the 8-bit grey rounds away most of a weak texture's +/-2 levels, and with them
// the correlation's sub-pixel precision), or the grey input as it is.
cv::Mat GreyF(const cv::Mat& img) {
  cv::Mat f;
  if (img.channels() == 1) {
    img.convertTo(f, CV_32F);
    return f;
  }
  cv::Mat c;
  img.convertTo(c, CV_32F);
  cv::cvtColor(c, f, img.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return f;
}
// ZNCC of the (2 r + 1)^2 windows at left (x, y) and right (x - d, y); -2 if outside or
// flat.
double Zncc(const cv::Mat& L, const cv::Mat& R, int x, int y, int d, int r) {
  if (y - r < 0 || y + r >= L.rows || x - r < 0 || x + r >= L.cols || x - d - r < 0 || x - d + r >= R.cols) return -2;
  return ZnccAt(L, R, x, x - d, y, r, -2);
}

// The refined match on the integer left pixel, or false when it is dropped.
bool RefineOnce(const cv::Mat& L, const cv::Mat& R, const cv::Mat& mask, const SparseMatchingOptions& o,
                SparseMatch* m);

// Refined at two window sizes (r and r + 2); a match whose two answers disagree by more
// than refine_agreement px sits where the correlation is not to be trusted.
bool RefineDisparity(const cv::Mat& L, const cv::Mat& R, const cv::Mat& mask, const SparseMatchingOptions& o,
                     SparseMatch* m) {
  SparseMatch a = *m, b = *m;
  if (!RefineOnce(L, R, mask, o, &a)) return false;
  if (o.refine_agreement > 0) {
    SparseMatchingOptions wide = o;
    wide.refine_radius = o.refine_radius + 2;
    wide.refine_min_mask_fraction = 0;  // the wider window may reach past the silhouette
    if (!RefineOnce(L, R, mask, wide, &b) || std::abs(a.disparity - b.disparity) > o.refine_agreement) return false;
    // The two agree: their mean (the small window's bias on slanted faces and the
    // parabola's scatter on a small window partly cancel).
    a.disparity = 0.5f * (a.disparity + b.disparity);
    a.right.x = a.left.x - a.disparity;
  }
  *m = a;
  return true;
}

bool RefineOnce(const cv::Mat& L, const cv::Mat& R, const cv::Mat& mask, const SparseMatchingOptions& o,
                SparseMatch* m) {
  const int x = static_cast<int>(std::lround(m->left.x)), y = static_cast<int>(std::lround(m->left.y));
  // The window must lie (almost) inside the mask: one straddling the silhouette mixes
  // the obstacle's disparity with the background's.
  if (!mask.empty()) {
    const int r = o.refine_radius;
    const cv::Rect win = cv::Rect(x - r, y - r, 2 * r + 1, 2 * r + 1) & cv::Rect(0, 0, mask.cols, mask.rows);
    if (cv::countNonZero(mask(win)) < o.refine_min_mask_fraction * (2 * r + 1) * (2 * r + 1)) return false;
  }
  const int d0 = static_cast<int>(std::lround(m->disparity));
  const int n = 2 * o.refine_search + 1;
  std::vector<double> z(n);
  int best = -1;
  for (int k = 0; k < n; ++k) {
    z[k] = Zncc(L, R, x, y, d0 - o.refine_search + k, o.refine_radius);
    if (best < 0 || z[k] > z[best]) best = k;
  }
  if (z[best] < o.refine_min_zncc || best == 0 || best == n - 1) return false;
  if (z[best - 1] <= -2 || z[best + 1] <= -2) return false;  // a window left the image
  const std::optional<double> off = ParabolaPeakOffset(z[best - 1], z[best], z[best + 1], 1e-9);
  if (!off) return false;  // no peak to refine
  const double d = d0 - o.refine_search + best + *off;
  m->left = cv::Point2f(static_cast<float>(x), static_cast<float>(y));
  m->right = cv::Point2f(static_cast<float>(x - d), static_cast<float>(y));
  m->disparity = static_cast<float>(d);
  return true;
}

}  // namespace

SparseMatchingResult MatchSparse(const cv::Mat& left, const cv::Mat& right, const cv::Mat& mask_left,
                                 const cv::Mat& mask_right, const SparseMatchingOptions& o, const cv::Mat& refine_left,
                                 const cv::Mat& refine_right) {
  o.Check();
  STEPOVER_CHECK(left.size() == right.size());
  STEPOVER_CHECK(refine_left.empty() == refine_right.empty());
  STEPOVER_CHECK(refine_left.empty() || (refine_left.type() == CV_32F && refine_right.type() == CV_32F &&
                                         refine_left.size() == left.size() && refine_right.size() == left.size()));
  StageTimer total;
  SparseMatchingResult out;
  const cv::Mat gl = Grey(left), gr = Grey(right);

  // SIFT restricted to the obstacle region in both images.
  StageTimer t_detect;
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create(o.max_features, o.octave_layers, o.contrast_threshold, o.edge_threshold,
                                            o.sigma);
  cv::Mat dl, dr;
  auto detect = [&](const cv::Mat& img, const cv::Mat& mask, std::vector<cv::KeyPoint>& kps, cv::Mat& desc) {
    cv::Rect roi(0, 0, img.cols, img.rows);
    if (!mask.empty() && o.crop_to_mask) {
      const cv::Rect bb = cv::boundingRect(mask);
      if (bb.area() == 0) return;
      roi = cv::Rect(bb.x - o.crop_margin, bb.y - o.crop_margin, bb.width + 2 * o.crop_margin,
                     bb.height + 2 * o.crop_margin) &
            roi;
    }
    sift->detectAndCompute(img(roi), mask.empty() ? cv::Mat() : mask(roi), kps, desc);
    for (auto& k : kps) k.pt += cv::Point2f(static_cast<float>(roi.x), static_cast<float>(roi.y));
  };
  detect(gl, mask_left, out.keypoints_left, dl);
  detect(gr, mask_right, out.keypoints_right, dr);
  out.detect_ms = t_detect.ms();

  StageTimer t_match;
  if (!out.keypoints_left.empty() && !out.keypoints_right.empty()) {
    cv::BFMatcher matcher(cv::NORM_L2);
    std::vector<std::vector<cv::DMatch>> lr, rl;
    matcher.knnMatch(dl, dr, lr, 2);
    if (o.mutual_check) matcher.knnMatch(dr, dl, rl, 1);
    for (const auto& m : lr) {
      if (m.empty()) continue;
      // Lowe's ratio test (a single candidate passes: nothing to confuse it with).
      if (m.size() >= 2 && m[0].distance > o.ratio * m[1].distance) continue;
      if (o.mutual_check && (rl[m[0].trainIdx].empty() || rl[m[0].trainIdx][0].trainIdx != m[0].queryIdx)) continue;
      SparseMatch s;
      s.left = out.keypoints_left[m[0].queryIdx].pt;
      s.right = out.keypoints_right[m[0].trainIdx].pt;
      s.disparity = s.left.x - s.right.x;
      s.distance = m[0].distance;
      s.size = out.keypoints_left[m[0].queryIdx].size;
      out.putative.push_back(s);
    }
  }
  // Rectified rig: a true match lies on the same row, at a positive disparity.
  for (const auto& s : out.putative)
    if (std::abs(s.left.y - s.right.y) <= o.row_tolerance && s.disparity >= o.min_disparity &&
        s.disparity <= o.max_disparity)
      out.row_consistent.push_back(s);
  out.match_ms = t_match.ms();

  StageTimer t_ransac;
  if (o.ransac && out.row_consistent.size() >= static_cast<size_t>(std::max(8, o.ransac_min_matches))) {
    std::vector<cv::Point2f> pl, pr;
    for (const auto& s : out.row_consistent) pl.push_back(s.left), pr.push_back(s.right);
    cv::setRNGSeed(static_cast<int>(o.seed & 0x7fffffff));
    std::vector<uchar> inl;
    cv::Mat F = cv::findFundamentalMat(pl, pr, cv::FM_RANSAC, o.ransac_threshold, o.ransac_confidence,
                                       o.ransac_max_iters, inl);
    if (!F.empty() && F.rows == 3) {
      out.fundamental = F.clone();
      for (size_t i = 0; i < inl.size(); ++i)
        if (inl[i]) out.ransac_inliers.push_back(out.row_consistent[i]);
    } else {
      out.ransac_inliers = out.row_consistent;  // degenerate configuration: the row constraint alone
    }
  } else {
    out.ransac_inliers = out.row_consistent;
  }
  out.ransac_ms = t_ransac.ms();

  StageTimer t_refine;
  if (o.refine_radius > 0) {
    std::set<std::pair<int, int>> seen;  // SIFT gives one keypoint per orientation: one match per pixel
    const cv::Mat fl = refine_left.empty() ? GreyF(left) : refine_left;
    const cv::Mat fr = refine_right.empty() ? GreyF(right) : refine_right;
    for (SparseMatch s : out.ransac_inliers) {
      if (RefineDisparity(fl, fr, mask_left, o, &s) && s.disparity >= o.min_disparity &&
          s.disparity <= o.max_disparity) {
        if (seen.insert({static_cast<int>(s.left.x), static_cast<int>(s.left.y)}).second) out.inliers.push_back(s);
      } else {
        ++out.refine_rejected;
      }
    }
  } else {
    out.inliers = out.ransac_inliers;
  }
  out.refine_ms = t_refine.ms();
  out.ms = total.ms();
  return out;
}

}  // namespace stepover::pipeline
