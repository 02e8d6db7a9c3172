#pragma once
// Stage 1 of the paper's method (sec. III, eqs. 1-4): colour segmentation in HSI against a floor
// reference patch, plus the points the paper leaves open (circular hue, undefined hue
// at low saturation, cast shadows, clean-up, choice of the obstacle component).
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <opencv2/core.hpp>

#include "core/calib.h"

namespace stepover::pipeline {

struct HsiSegmentationOptions {
  // Floor reference patch (eq. 2), M x N pixels. Negative = automatic: a strip at the
  // bottom centre of the image, `patch_width_frac` x `patch_height_frac` of its size,
  // `patch_bottom_margin` pixels above the bottom row.
  int patch_x = -1, patch_y = -1, patch_width = -1, patch_height = -1;
  double patch_width_frac = 0.3;
  double patch_height_frac = 0.08;
  int patch_bottom_margin = 4;
  // Neighbourhood W of eq. 3 (the paper: 4x4).
  int neighbourhood = 4;
  // Thresholds of eq. 4: hue difference HT (degrees) and saturation difference ST.
  double hue_threshold = 20.0;
  double saturation_threshold = 0.08;
  // Eq. 4's thresholds, at least the floor's own spread (0 = off, the paper's fixed HT and
  // ST): raised to `floor_spread_factor` times the `floor_spread_quantile` quantile of F
  // and of G over the reference patch's own pixels (their W means, as every pixel is
  // judged). A floor whose 4 x 4 means vary more than HT (noise in dim light, a patterned
  // floor) would otherwise differ from its own reference. FloorReference records the
  // thresholds used.
  double floor_spread_quantile = 0;
  double floor_spread_factor = 1.0;
  // Open point 1: hue is an angle. true: circular means (of unit hue vectors) and
  // circular differences (350 deg apart = 10 deg); false: the paper's literal |h - HA|.
  bool circular_hue = true;
  // Open point 2: below this saturation (pixel mean or floor's SA) hue is undefined and
  // F is not used; the pixel is judged by G and, when `intensity_fallback`, by its
  // intensity relative to the floor's (|i - IA| / IA >= intensity_threshold).
  // 0 disables the rule (the paper: hue always used).
  double min_saturation_for_hue = 0.04;
  bool intensity_fallback = true;
  double intensity_threshold = 0.25;
  // Open point 3: cast shadows lower I at similar chromaticity. A pixel flagged only
  // because of a shadow (i / IA in [shadow_min_ratio, shadow_max_ratio] and normalised
  // rg-chromaticity within shadow_chroma_tol of the floor's) stays floor.
  bool shadow_handling = true;
  double shadow_min_ratio = 0.15;
  double shadow_max_ratio = 0.9;
  double shadow_chroma_tol = 0.035;
  // Morphological clean-up: opening then closing with an elliptical kernel (pixels,
  // odd; 0 = none), and filling holes inside the obstacle.
  int open_kernel = 5;
  int close_kernel = 7;
  bool fill_holes = true;
  // The 4x4 means of eq. 3 widen the obstacle by about two pixels; within this many
  // pixels of the chosen component's border, keep only the pixels that eq. 4 also calls
  // obstacle on their own (unaveraged) hue and saturation. 0 = off (the paper).
  int boundary_refine = 3;
  // Connected components smaller than this (pixels) are dropped.
  int min_component_area = 150;
  // The walking path: half width (m) about the floor frame's X axis (needs the calib's
  // floor plane); without one, the central `path_width_frac` of the image columns.
  double path_half_width = 0.25;
  double path_width_frac = 0.6;

  void Check() const;
};

// The floor reference of eq. 2, as measured in one image.
struct FloorReference {
  cv::Rect patch;
  double hue_mean = 0;         // HA, degrees
  double saturation_mean = 0;  // SA
  double intensity_mean = 0;   // IA (for the low-saturation and shadow rules), [0,1]
  cv::Vec2d chroma{1.0 / 3, 1.0 / 3};  // mean normalised (r, g)
  bool hue_defined = true;     // SA >= min_saturation_for_hue
  // The thresholds eq. 4 uses with this reference (HsiSegmentationOptions's, or raised
  // to the patch's spread); 0: the options' own.
  double hue_threshold = 0, saturation_threshold = 0;
};

struct HsiSegmentationResult {
  cv::Mat mask;          // CV_8U, 255 = the chosen obstacle component
  cv::Mat candidates;    // CV_8U, 255 = every obstacle pixel after clean-up (all components)
  cv::Mat segmented;     // the input with the background set to black (as in the paper)
  FloorReference floor;
  int components = 0;    // components kept after the area filter
  int mask_area = 0;
  cv::Rect bbox;
  int shadow_pixels = 0;        // flagged by eq. 4 but kept as floor by the shadow rule
  int hue_undefined_pixels = 0; // judged without hue
  bool found = false;
  std::string reason;    // why no obstacle was found
  double ms = 0;
  nlohmann::json Figures() const;
};

// Raw per-pixel HSI of eq. 1 (CV_32FC3: H degrees [0,360), S [0,1], I [0,1]) of a BGR image.
cv::Mat BgrToHsi(const cv::Mat& bgr);

// The mean colour in [0, 1] of the k x k neighbourhood of pixels of a BGR image, the
// border reflected at the image's edges: bit for bit cv::blur's (ksize k, anchor at the
// centre, BORDER_REFLECT) of the image converted to CV_32FC3 in [0, 1], at that pixel (the
// window's sum of the converted levels is exact in double: multiples of 2^-31 below 16).
// For the shadow rule, which needs it at few pixels. Pixels asked for along a row slide
// the window (its columns' sums are kept); any other order works too. Holds a reference
// to `bgr`.
class MeanColourCursor {
 public:
  MeanColourCursor(const cv::Mat& bgr, int k);
  cv::Vec3f At(int x, int y);

 private:
  cv::Vec3d Column(int xc, int y) const;
  const cv::Mat& bgr_;
  int k_, head_ = 0, x_ = 0, y_ = -1;
  std::vector<cv::Vec3d> cols_;
};

// The k x k mean of a CV_32F plane (a view or a whole image: the border reflected at its
// own edges): cv::blur's (ksize k, anchor at the centre, BORDER_REFLECT | BORDER_ISOLATED)
// bit for bit wherever the windows' sums are exact in double, which they are for the HSI
// planes: S and I are 0 or above 1/766, and the hue's cosine and sine 0 or above 1.19e-8
// in magnitude (all 2^24 colours), multiples of 2^-50 whose sums over 16 stay exact
// unless they pass 8 in magnitude; cv::blur keeps running sums, this one sums each window.
cv::Mat BoxMeanPlane(const cv::Mat& plane, int k);

// Eqs. 1-4 + clean-up + choice of the obstacle. `calib` (optional) gives the floor plane
// for the walking path; `reference` (optional) reuses another image's floor reference.
// `overlapping` (optional, CV_8U, the image's size): the obstacle is instead the component
// with the most pixels where it is non-zero (the nearest of those tied; none without any).
HsiSegmentationResult SegmentObstacle(const cv::Mat& bgr, const HsiSegmentationOptions& options,
                                      const StereoCalib* calib = nullptr, const FloorReference* reference = nullptr,
                                      const cv::Mat* overlapping = nullptr);

// Whether the obstacle's mask holds more than `max_fraction` of its own floor reference
// patch: the patch was not obstacle-free floor (a box's shadow lay on it, or the lit
// floor all differed from it).
bool HoldsFloorPatch(const HsiSegmentationResult& r, double max_fraction);

// SegmentObstacle with an obstacle-free reference patch (the paper's "obstacle-free
// M x N patch of floor in front of the robot"): a mask that holds its own patch
// (HoldsFloorPatch) is redone from a patch of the same size in the bottom-left, then
// bottom-right, corner; the first that leaves its own patch is returned and the one from
// the options' patch goes to *first (when given; `*moved` says so). With none, the
// options' patch's stands. max_fraction <= 0: SegmentObstacle alone. The options'
// floor_spread_quantile applies only after that: when every patch's mask holds it, the
// three patches are tried again with thresholds raised to the floor's spread (the floor
// differs from its own reference by more than HT or ST).
HsiSegmentationResult SegmentObstacleFreePatch(const cv::Mat& bgr, const HsiSegmentationOptions& options,
                                               const StereoCalib* calib, double max_fraction,
                                               HsiSegmentationResult* first = nullptr, bool* moved = nullptr);

// The right image's mask: segment `right_bgr` with the left image's floor reference and
// keep the component that overlaps most the left mask swept left by [0, max_disparity].
// The image is segmented around that band first, and as a whole only where the choice
// made there could differ (a component with pixels in the band reaching the area's edge,
// or a tie): the same mask either way. `whole_image` segments it as a whole at once (for
// tests). The result's candidates and pixel counts cover the area segmented.
HsiSegmentationResult SegmentRightFromLeft(const cv::Mat& right_bgr, const HsiSegmentationResult& left,
                                           const HsiSegmentationOptions& options, double max_disparity,
                                           bool whole_image = false);

// The left mask swept left by every disparity in [min_disparity, max_disparity]: where
// the obstacle can appear in the right image of a rectified pair.
cv::Mat SweepMaskLeft(const cv::Mat& mask, int min_disparity, int max_disparity);

}  // namespace stepover::pipeline
