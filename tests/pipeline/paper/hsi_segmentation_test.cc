// HSI segmentation (eqs. 1-4 + the open points) against the renderer's mask_left.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "pipeline/paper/hsi_segmentation.h"
#include "tests/pipeline/paper_test_util.h"

namespace stepover::pipeline {
namespace {
namespace hsi_segmentation_test {
using namespace paper_testing;

TEST(HsiSegmentation, Eq1KnownColours) {
  cv::Mat bgr(1, 4, CV_8UC3);
  bgr.at<cv::Vec3b>(0, 0) = {0, 0, 255};    // red: H 0, S 1
  bgr.at<cv::Vec3b>(0, 1) = {0, 255, 0};    // green: H 120
  bgr.at<cv::Vec3b>(0, 2) = {255, 0, 0};    // blue: H 240 (B > G branch)
  bgr.at<cv::Vec3b>(0, 3) = {128, 128, 128};  // grey: S 0
  const cv::Mat hsi = BgrToHsi(bgr);
  EXPECT_NEAR(hsi.at<cv::Vec3f>(0, 0)[0], 0.0, 1e-3);
  EXPECT_NEAR(hsi.at<cv::Vec3f>(0, 0)[1], 1.0, 1e-6);
  EXPECT_NEAR(hsi.at<cv::Vec3f>(0, 1)[0], 120.0, 1e-3);
  EXPECT_NEAR(hsi.at<cv::Vec3f>(0, 2)[0], 240.0, 1e-3);
  EXPECT_NEAR(hsi.at<cv::Vec3f>(0, 3)[1], 0.0, 1e-6);
  EXPECT_NEAR(hsi.at<cv::Vec3f>(0, 3)[2], 128.0 / 255.0, 1e-6);
}

// Eq. 1 computed per pixel from scratch, as the paper writes it: BgrToHsi must give these
// bits (it computes each distinct colour's hue once).
cv::Vec3f HsiOfPixel(const cv::Vec3b& p) {
  const double B = p[0] / 255.0, G = p[1] / 255.0, R = p[2] / 255.0;
  const double num = 0.5 * ((R - G) + (R - B));
  const double den = std::sqrt((R - G) * (R - G) + (R - B) * (G - B));
  double h = 0;
  if (den > 1e-12) {
    h = std::acos(std::clamp(num / den, -1.0, 1.0)) * 180.0 / 3.14159265358979323846;
    if (B > G) h = 360.0 - h;
  }
  const double sum = R + G + B;
  const double s = sum > 1e-12 ? 1.0 - 3.0 * std::min({R, G, B}) / sum : 0.0;
  return {static_cast<float>(h), static_cast<float>(s), static_cast<float>(sum / 3.0)};
}

// Every colour at its own bits: 200 000 pixels drawn from 70 000 colours (so most repeat,
// and more colours than the hue cache has slots), greys and black among them.
TEST(HsiSegmentation, Eq1BitExactOverManyColours) {
  cv::RNG rng(12345);
  std::vector<cv::Vec3b> palette(70000);
  for (cv::Vec3b& c : palette) c = cv::Vec3b(rng.uniform(0, 256), rng.uniform(0, 256), rng.uniform(0, 256));
  palette[0] = {0, 0, 0}, palette[1] = {255, 255, 255}, palette[2] = {7, 7, 7};
  cv::Mat bgr(400, 500, CV_8UC3);
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) bgr.at<cv::Vec3b>(y, x) = palette[rng.uniform(0, (int)palette.size())];
  const cv::Mat hsi = BgrToHsi(bgr);
  int differ = 0;
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3f want = HsiOfPixel(bgr.at<cv::Vec3b>(y, x)), got = hsi.at<cv::Vec3f>(y, x);
      differ += std::memcmp(&want, &got, sizeof want) != 0;
    }
  EXPECT_EQ(differ, 0);
  EXPECT_EQ(BgrToHsi(bgr.rowRange(0, 1)).at<cv::Vec3f>(0, 3)[0], hsi.at<cv::Vec3f>(0, 3)[0]);
}

// A floor of hue ~355 deg and a patch of hue ~5 deg: 10 deg apart on the circle, 350
// apart on the line. Circular handling keeps it floor; the literal |h - HA| does not.
TEST(HsiSegmentation, CircularHue) {
  cv::Mat hsv(120, 160, CV_8UC3, cv::Scalar(178, 160, 200));  // OpenCV H in [0,180): 356 deg
  cv::rectangle(hsv, cv::Rect(60, 30, 40, 40), cv::Scalar(2, 160, 200), cv::FILLED);  // 4 deg
  cv::Mat bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  HsiSegmentationOptions o;
  o.hue_threshold = 20;
  o.min_component_area = 50;
  o.circular_hue = true;
  EXPECT_FALSE(SegmentObstacle(bgr, o).found);
  o.circular_hue = false;
  const HsiSegmentationResult lit = SegmentObstacle(bgr, o);
  ASSERT_TRUE(lit.found);
  EXPECT_GT(lit.mask_area, 1000);
}

TEST(HsiSegmentation, PaperBoxIoU) {
  const render::StereoPair& clean = CleanPaperBoxPair();
  const HsiSegmentationResult seg = SegmentObstacle(clean.left, HsiSegmentationOptions{}, &clean.calib);
  ASSERT_TRUE(seg.found) << seg.reason;
  const double iou = IoU(seg.mask, GtMask(clean.mask_left));
  std::printf("paper_box clean: IoU %.4f, mask %d px, shadow pixels %d\n", iou, seg.mask_area, seg.shadow_pixels);
  EXPECT_GE(iou, 0.9);
  // The background is black (as in the paper) and the obstacle is kept.
  EXPECT_EQ(cv::countNonZero(seg.segmented.reshape(1) != 0) > 0, true);
  cv::Mat outside;
  cv::cvtColor(seg.segmented, outside, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(cv::countNonZero(outside & ~seg.mask), 0);

  render::Scene noisy = CleanPaperBox();
  noisy.sensor.read_sigma = 4.0;
  noisy.sensor.full_well = 6000;
  noisy.render.spp = 4;  // the scene's own
  const render::StereoPair np = Render(noisy);
  const HsiSegmentationResult sn = SegmentObstacle(np.left, HsiSegmentationOptions{}, &np.calib);
  ASSERT_TRUE(sn.found) << sn.reason;
  const double iou_n = IoU(sn.mask, GtMask(np.mask_left));
  std::printf("paper_box read noise 4 DN: IoU %.4f\n", iou_n);
  EXPECT_GE(iou_n, 0.8);

  // The right image's mask against mask_right.
  const HsiSegmentationResult sr = SegmentRightFromLeft(clean.right, seg, HsiSegmentationOptions{}, 120);
  ASSERT_TRUE(sr.found);
  EXPECT_GE(IoU(sr.mask, GtMask(clean.mask_right)), 0.9);
}

// The shadow rule is what keeps the box's cast shadow out of the mask: without it the
// shadow joins the box and the IoU drops.
TEST(HsiSegmentation, ShadowRuleMatters) {
  render::Scene s = CleanPaperBox();
  s.render.spp = 4;
  const render::StereoPair p = Render(s);
  HsiSegmentationOptions with, without;
  without.shadow_handling = false;
  const HsiSegmentationResult a = SegmentObstacle(p.left, with, &p.calib);
  const HsiSegmentationResult b = SegmentObstacle(p.left, without, &p.calib);
  ASSERT_TRUE(a.found);
  const double ia = IoU(a.mask, GtMask(p.mask_left)), ib = b.found ? IoU(b.mask, GtMask(p.mask_left)) : 0.0;
  std::printf("IoU with shadow rule %.4f, without %.4f\n", ia, ib);
  EXPECT_GT(ia, ib + 0.05);
}

// A speck of another colour on the floor before the box is the component nearest the
// robot; `overlapping` chooses by the region given instead (the robust method gives the
// region where something stands above the floor).
TEST(HsiSegmentation, OverlappingChoosesTheComponentOverTheRegion) {
  const render::StereoPair& p = CleanPaperBoxPair();
  const cv::Mat truth = GtMask(p.mask_left);
  const cv::Rect box = cv::boundingRect(truth);
  cv::Mat left = p.left.clone();
  // 16 x 16 px of saturated blue between the box and the floor reference patch (the
  // bottom 8 % of the rows but 4).
  const int patch_top = static_cast<int>(0.92 * left.rows) - 4;
  const int cx = box.x + box.width / 2, cy = (box.br().y + patch_top) / 2;
  const cv::Rect speck(cx - 8, cy - 8, 16, 16);
  ASSERT_LT(box.br().y, speck.y);
  ASSERT_LT(speck.br().y, patch_top);
  left(speck).setTo(cv::Scalar(200, 40, 20));
  HsiSegmentationOptions o;
  const HsiSegmentationResult nearest = SegmentObstacle(left, o, &p.calib);
  ASSERT_TRUE(nearest.found);
  EXPECT_EQ(nearest.bbox & speck, nearest.bbox);  // the speck
  cv::Mat region;
  cv::dilate(truth, region, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(7, 7)));
  const HsiSegmentationResult over = SegmentObstacle(left, o, &p.calib, &nearest.floor, &region);
  ASSERT_TRUE(over.found);
  const double iou = IoU(over.mask, truth);
  std::printf("IoU of the component over the region %.4f\n", iou);
  EXPECT_GT(iou, 0.9);
  EXPECT_EQ(cv::countNonZero(over.mask(speck)), 0);
  // A region that touches no component: none.
  cv::Mat nowhere = cv::Mat::zeros(left.size(), CV_8U);
  nowhere(cv::Rect(0, 0, 8, 8)).setTo(255);
  const HsiSegmentationResult none = SegmentObstacle(left, o, &p.calib, &nearest.floor, &nowhere);
  EXPECT_FALSE(none.found);
  EXPECT_NE(none.reason.find("overlaps"), std::string::npos) << none.reason;
}

// A mask holds its floor patch when more than the fraction of the patch's pixels are in
// it; without a patch, or with nothing found, it holds none. On clean paper_box the
// bottom-centre patch is floor: the segmentation is not redone.
TEST(HsiSegmentation, HoldsFloorPatch) {
  HsiSegmentationResult r;
  r.found = true;
  r.mask = cv::Mat::zeros(100, 100, CV_8U);
  r.floor.patch = cv::Rect(40, 80, 20, 10);
  r.mask(cv::Rect(40, 80, 11, 10)).setTo(255);  // 110 of the patch's 200 pixels
  EXPECT_TRUE(HoldsFloorPatch(r, 0.5));
  EXPECT_FALSE(HoldsFloorPatch(r, 0.6));
  r.found = false;
  EXPECT_FALSE(HoldsFloorPatch(r, 0.5));
  r.found = true;
  r.floor.patch = cv::Rect();
  EXPECT_FALSE(HoldsFloorPatch(r, 0.5));

  const render::StereoPair& p = CleanPaperBoxPair();
  bool moved = true;
  const HsiSegmentationResult once = SegmentObstacle(p.left, HsiSegmentationOptions{}, &p.calib);
  const HsiSegmentationResult free = SegmentObstacleFreePatch(p.left, HsiSegmentationOptions{}, &p.calib, 0.5,
                                                              nullptr, &moved);
  EXPECT_FALSE(moved);
  EXPECT_EQ(cv::countNonZero(once.mask != free.mask), 0);
  EXPECT_EQ(free.floor.patch, once.floor.patch);
}

// paper_box with read noise 4 DN at the scene's own spp, rendered once.
const render::StereoPair& NoisyPaperBoxPair() {
  static const render::StereoPair pair = [] {
    render::Scene noisy = CleanPaperBox();
    noisy.sensor.read_sigma = 4.0;
    noisy.render.spp = 4;
    return Render(noisy);
  }();
  return pair;
}

// The right image is segmented around the left mask's band first: the mask is the one a
// segmentation of the whole image gives, on rendered pairs and where a component in the
// band goes on far past that area (the whole image decides).
TEST(HsiSegmentation, RightMaskAsFromTheWholeImage) {
  const render::StereoPair& clean = CleanPaperBoxPair();
  const render::StereoPair& np = NoisyPaperBoxPair();
  for (const render::StereoPair* p : {&clean, &np}) {
    const HsiSegmentationResult l = SegmentObstacle(p->left, HsiSegmentationOptions{}, &p->calib);
    ASSERT_TRUE(l.found);
    for (const double max_d : {40.0, 120.0}) {
      const HsiSegmentationResult a = SegmentRightFromLeft(p->right, l, HsiSegmentationOptions{}, max_d);
      const HsiSegmentationResult b = SegmentRightFromLeft(p->right, l, HsiSegmentationOptions{}, max_d, true);
      ASSERT_TRUE(a.found && b.found);
      EXPECT_EQ(cv::countNonZero(a.mask != b.mask), 0) << max_d;
      EXPECT_EQ(a.mask_area, b.mask_area);
    }
  }
  // A red box on a green floor; in the right image a red bar joins it and runs on to the
  // image's right edge, far past the band.
  cv::Mat left(160, 240, CV_8UC3, cv::Scalar(60, 120, 90)), right = left.clone();
  cv::rectangle(left, cv::Rect(100, 60, 30, 40), cv::Scalar(30, 30, 200), cv::FILLED);
  cv::rectangle(right, cv::Rect(80, 60, 30, 40), cv::Scalar(30, 30, 200), cv::FILLED);
  cv::rectangle(right, cv::Rect(100, 70, 140, 8), cv::Scalar(30, 30, 200), cv::FILLED);
  const HsiSegmentationResult l = SegmentObstacle(left, HsiSegmentationOptions{});
  ASSERT_TRUE(l.found) << l.reason;
  const HsiSegmentationResult a = SegmentRightFromLeft(right, l, HsiSegmentationOptions{}, 20);
  const HsiSegmentationResult b = SegmentRightFromLeft(right, l, HsiSegmentationOptions{}, 20, true);
  ASSERT_TRUE(a.found && b.found);
  EXPECT_EQ(cv::countNonZero(a.mask != b.mask), 0);
  EXPECT_EQ(a.mask.at<uchar>(73, 235), 255);  // the bar's far end
  EXPECT_EQ(a.mask.at<uchar>(80, 90), 255);   // the box
  EXPECT_EQ(a.mask.at<uchar>(120, 90), 0);    // the floor
}

// The shadow rule's mean colours are cv::blur's of the image in [0, 1], bit for bit, at
// every pixel (the borders too) and neighbourhood size: asked for along each row (the
// window slides), and in a scattered order (it is rebuilt).
TEST(HsiSegmentation, MeanColourCursorIsTheBlurs) {
  const render::StereoPair& clean = CleanPaperBoxPair();
  const cv::Mat img = clean.left(cv::Rect(200, 150, 61, 47));
  cv::Mat f;
  img.convertTo(f, CV_32FC3, 1.0 / 255.0);
  auto same = [](const cv::Vec3f& a, const cv::Vec3f& b) { return a[0] == b[0] && a[1] == b[1] && a[2] == b[2]; };
  for (const int k : {1, 3, 4, 5}) {
    cv::Mat blurred;
    cv::blur(f, blurred, cv::Size(k, k), cv::Point(-1, -1), cv::BORDER_REFLECT);
    MeanColourCursor rows(img, k), scattered(img, k);
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols; x += 1 + (x % 3)) {  // steps of 1 to 3: slides and jumps
        ASSERT_TRUE(same(rows.At(x, y), blurred.at<cv::Vec3f>(y, x))) << k << " " << x << "," << y;
      }
    for (int i = 0; i < 500; ++i) {
      const int x = (i * 37) % img.cols, y = (i * 11) % img.rows;
      ASSERT_TRUE(same(scattered.At(x, y), blurred.at<cv::Vec3f>(y, x))) << k << " " << x << "," << y;
    }
  }
}

// The neighbourhood means of the HSI planes, each window summed, are cv::blur's (running
// sums) bit for bit: on a rendered image's S, I and hue unit vector, whole and a view, for
// k = 1, 3, 4, 5.
TEST(HsiSegmentation, BoxMeanPlaneIsTheBlurs) {
  const render::StereoPair& clean = CleanPaperBoxPair();
  const render::StereoPair& np = NoisyPaperBoxPair();
  for (const cv::Mat* img : {&clean.left, &np.left}) {
    std::vector<cv::Mat> ch;
    cv::split(BgrToHsi(*img), ch);
    cv::Mat c(ch[0].size(), CV_32F), sn(ch[0].size(), CV_32F);
    for (int y = 0; y < c.rows; ++y)
      for (int x = 0; x < c.cols; ++x) {
        const float a = static_cast<float>(ch[0].at<float>(y, x) * 3.14159265358979323846 / 180.0);
        c.at<float>(y, x) = std::cos(a), sn.at<float>(y, x) = std::sin(a);
      }
    for (const cv::Mat& plane : {ch[1], ch[2], c, sn})
      for (const cv::Mat& p : {plane, plane(cv::Rect(101, 37, 203, 150))})
        for (const int k : {1, 3, 4, 5}) {
          cv::Mat want;
          cv::blur(p, want, cv::Size(k, k), cv::Point(-1, -1), cv::BORDER_REFLECT | cv::BORDER_ISOLATED);
          ASSERT_EQ(cv::countNonZero(BoxMeanPlane(p, k) != want), 0) << k << " " << p.size();
        }
  }
}

TEST(HsiSegmentation, SweepMaskLeft) {
  cv::Mat m = cv::Mat::zeros(5, 20, CV_8U);
  m.at<uchar>(2, 15) = 255;
  const cv::Mat s = SweepMaskLeft(m, 2, 5);
  EXPECT_EQ(cv::countNonZero(s), 4);
  EXPECT_EQ(s.at<uchar>(2, 10), 255);
  EXPECT_EQ(s.at<uchar>(2, 13), 255);
  EXPECT_EQ(s.at<uchar>(2, 14), 0);
}

}  // namespace hsi_segmentation_test
}  // namespace
}  // namespace stepover::pipeline
