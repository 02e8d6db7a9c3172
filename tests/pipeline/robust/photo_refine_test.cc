// Photometric refinement of a box (photo_refine.h) on a rendered pair: a plain box, whose
// faces give SGBM no disparity, on a tiled floor. A face placed 30 mm short or long moves
// back to the rendered box (within 2 mm; the face towards the cameras, whose outline both
// images show: the far face, placed by the top's far edge alone on this tiled floor, came
// out 7 mm long from 30 mm short, and 30 mm long gave no significant move); the rendered
// box stays where it is; flat images move nothing.
#include <cmath>

#include <gtest/gtest.h>

#include "pipeline/robust/photo_refine.h"
#include "tests/pipeline/robust_test_util.h"

namespace stepover::pipeline {
namespace {
namespace photo_refine_test {

struct Rendered {
  render::StereoPair pair;
  FloorFrame frame;
  Box truth;   // in the floor frame (the world's: the camera has no yaw)
  double depth = 0;
};

const Rendered& PlainBox() {
  static const Rendered r = [] {
    render::Scene s = testing::LoadRepoScene("paper_box", 4);
    render::BoxSpec& b = s.boxes.at(0);
    b.length = 0.16, b.width = 0.09, b.height = 0.07, b.yaw = 25.0;
    b.position = {0.55, 0.02};
    b.material.texture.type = render::Texture::Type::kNone;
    b.material.color = {0.6, 0.6, 0.62};
    Rendered out;
    out.pair = testing::Render(s);
    const auto& p = out.pair.truth.at("floor_plane_left");
    Plane floor;
    floor.n = Eigen::Vector3d(p.at(0).get<double>(), p.at(1).get<double>(), p.at(2).get<double>());
    floor.d = p.at(3).get<double>();
    out.frame = MakeFloorFrame(floor);
    out.truth = b.AsBox();
    out.depth = out.frame.ToCamera(Eigen::Vector3d(b.position.x(), b.position.y(), b.height / 2)).z();
    return out;
  }();
  return r;
}

// `b` with its -x face (the box's own x axis; the face towards the cameras) moved
// outward by delta (m).
Box WithFace(Box b, double delta) {
  const double a = Deg2Rad(b.yaw_deg);
  b.size_x += delta;
  b.cx -= std::cos(a) * delta / 2, b.cy -= std::sin(a) * delta / 2;
  return b;
}

PhotoRefineResult Refine(const Rendered& r, const Box& start, const PhotoRefineOptions& o = {}) {
  return RefineBoxPhotometric(r.pair.left, r.pair.right, r.pair.calib, r.frame, start, r.depth, o);
}

TEST(PhotoRefine, ShortFaceMovesOutToTheBox) {
  const Rendered& r = PlainBox();
  const PhotoRefineResult res = Refine(r, WithFace(r.truth, -0.03));
  ASSERT_TRUE(res.ran);
  ASSERT_FALSE(res.moves.empty());
  EXPECT_NEAR(res.box.length(), r.truth.length(), 0.002);
  EXPECT_NEAR(res.box.width(), r.truth.width(), 0.003);
  EXPECT_LT(res.cost_after, res.cost_before);
  EXPECT_GE(res.moves.front().tstat, PhotoRefineOptions{}.min_tstat);
}

TEST(PhotoRefine, LongFaceMovesInToTheBox) {
  const Rendered& r = PlainBox();
  const PhotoRefineResult res = Refine(r, WithFace(r.truth, 0.03));
  ASSERT_TRUE(res.ran);
  EXPECT_NEAR(res.box.length(), r.truth.length(), 0.002);
  EXPECT_NEAR(res.box.width(), r.truth.width(), 0.003);
}

TEST(PhotoRefine, TheRenderedBoxStays) {
  const Rendered& r = PlainBox();
  const PhotoRefineResult res = Refine(r, r.truth);
  ASSERT_TRUE(res.ran);
  EXPECT_NEAR(res.box.length(), r.truth.length(), 0.003);
  EXPECT_NEAR(res.box.width(), r.truth.width(), 0.003);
  EXPECT_DOUBLE_EQ(res.box.height(), r.truth.height());
}

// The result keeps the contract's order (size_x >= size_y) and says when that swapped the
// input's axes (the method's sigmas follow their extents).
TEST(PhotoRefine, SwappedAxesAreReported) {
  const Rendered& r = PlainBox();
  Box turned = r.truth;
  std::swap(turned.size_x, turned.size_y);
  turned.yaw_deg += 90;
  const PhotoRefineResult res = Refine(r, turned);
  EXPECT_TRUE(res.swapped);
  EXPECT_GE(res.box.size_x, res.box.size_y);
  EXPECT_NEAR(res.box.length(), r.truth.length(), 0.003);
  const PhotoRefineResult same = Refine(r, r.truth);
  EXPECT_FALSE(same.swapped);
}

TEST(PhotoRefine, InsignificantMovesAreNotMade) {
  const Rendered& r = PlainBox();
  PhotoRefineOptions o;
  o.min_tstat = 1e9;
  const Box start = WithFace(r.truth, -0.03);
  const PhotoRefineResult res = Refine(r, start, o);
  EXPECT_TRUE(res.moves.empty());
  EXPECT_DOUBLE_EQ(res.box.length(), start.length());
  EXPECT_GT(res.max_tstat[1], 0.0);  // the short face's best position was found, and refused
}

// Flat images: every pixel a position changes costs the hidden margin more or less alike,
// so no position differs significantly.
TEST(PhotoRefine, FlatImagesMoveNothing) {
  const Rendered& r = PlainBox();
  const cv::Mat grey(r.pair.left.size(), CV_8UC3, cv::Scalar(128, 128, 128));
  const Box start = WithFace(r.truth, -0.03);
  const PhotoRefineResult res =
      RefineBoxPhotometric(grey, grey, r.pair.calib, r.frame, start, r.depth, PhotoRefineOptions{});
  ASSERT_TRUE(res.ran);
  EXPECT_TRUE(res.moves.empty());
  EXPECT_DOUBLE_EQ(res.box.length(), start.length());
  EXPECT_DOUBLE_EQ(res.box.width(), start.width());
}

}  // namespace photo_refine_test
}  // namespace
}  // namespace stepover::pipeline
