#pragma once
// The grey images the matchers see. The paper matches "the obstacle region"; on a
// saturated-colour object the luma (0.299 R + 0.587 G + 0.114 B) throws away most of
// the texture's contrast, so the colour can be projected on its principal axis inside
// the mask instead (the direction in which texture and shading move the colour), and
// SIFT's input can be locally contrast-normalised.
#include <opencv2/core.hpp>

#include "core/image_area.h"

namespace stepover::pipeline {

struct MatchingImageOptions {
  enum class Grey { kLuma, kPrincipal };
  // kLuma: OpenCV's BGR2GRAY; kPrincipal: projection on the first principal axis of the
  // left image's colours inside the mask (the same axis for both images).
  Grey grey = Grey::kLuma;
  // SIFT input only: subtract a Gaussian-blurred copy (sigma px) and divide by the local
  // standard deviation (same sigma) + `normalise_floor`, mapped to 8 bits. 0 = off.
  double normalise_sigma = 0.0;
  double normalise_floor = 0.5;
  // Gaussian pre-smoothing (sigma px, 0 = off) of both grey images for the correlation
  // (`left`, `right`; SIFT's 8-bit input is left as it is: SIFT builds its own scale space). Sensor noise is white (independent per pixel) while an obstacle's
  // texture lives at several pixels, so a small blur raises the texture-to-noise ratio
  // (and with it the true match's ZNCC) at little cost in detail.
  double smooth_sigma = 0.0;

  void Check() const;
};

struct MatchingImages {
  cv::Mat left, right;          // CV_32F grey (for correlation)
  cv::Mat left_8u, right_8u;    // CV_8U (for SIFT)
  cv::Vec3d axis{0.114, 0.587, 0.299};  // BGR weights used
};

// Where the matchers read the images (default: all of them).
struct MatchingAreas {
  cv::Rect left = kWholeImage, right = kWholeImage;        // the correlation images
  cv::Rect left_8u = kWholeImage, right_8u = kWholeImage;  // SIFT's inputs
};

// With areas, the images are computed there only: the correlation images `left`, `right`
// are smoothed (smooth_sigma) within theirs, each pixel as in the whole smoothed image, and
// hold the unsmoothed projection around them; SIFT's 8-bit images are exact within theirs.
// Elsewhere (beyond the smoothing's reach) the projection is 0. Without normalise_sigma
// only: with it, SIFT's input is computed over the whole image.
MatchingImages MakeMatchingImages(const cv::Mat& left_bgr, const cv::Mat& right_bgr, const cv::Mat& mask_left,
                                  const MatchingImageOptions& options, const MatchingAreas& areas = MatchingAreas{});

}  // namespace stepover::pipeline
