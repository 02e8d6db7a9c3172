#include "core/rectify.h"

#include <string>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace stepover {

namespace {
// One eye: maps from the rectified image (P_i, rotated by R_i) back into the
// distorted original (K, D), then a remap. Bicubic rather than bilinear: bilinear
// weights low-pass the image by an amount that changes with the sub-pixel phase, which
// the matchers see as noise (tests/core/rectify_test.cc: p95 feature offset 0.23 ->
// 0.13 px, the paper method's length on the re-rectified pair 1.6 -> 0.4 mm from the
// original's). Pixels that fall outside the original are black, as in OpenCV's
// stereo_match sample.
cv::Mat RectifyEye(const cv::Mat& image, const cv::Matx33d& K, const cv::Mat& D, const cv::Matx33d& R,
                   const cv::Matx34d& P, const cv::Size& size) {
  cv::Mat map1, map2;
  cv::initUndistortRectifyMap(cv::Mat(K), D, cv::Mat(R), cv::Mat(P), size, CV_32FC1, map1, map2);
  cv::Mat out;
  cv::remap(image, out, map1, map2, cv::INTER_CUBIC, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  return out;
}
}  // namespace

RectifiedPair Rectify(const cv::Mat& left, const cv::Mat& right, const StereoCalib& calib) {
  if (left.empty() || right.empty()) throw InputError("", "left/right image", "two non-empty images");
  const cv::Size size(calib.image_width, calib.image_height);
  if (left.size() != size || right.size() != size)
    throw InputError("calib.yml", "image_width/image_height",
                     "the images' size " + std::to_string(left.cols) + "x" + std::to_string(left.rows) + " / " +
                         std::to_string(right.cols) + "x" + std::to_string(right.rows) + ", got " +
                         std::to_string(size.width) + "x" + std::to_string(size.height));
  if (calib.P1(0, 0) <= 0 || calib.baseline() <= 0)
    throw InputError("calib.yml", "P1/P2", "a rectified projection pair (cv::stereoRectify's P1, P2)");

  RectifiedPair out;
  out.left = RectifyEye(left, calib.K1, calib.D1, calib.R1, calib.P1, size);
  out.right = RectifyEye(right, calib.K2, calib.D2, calib.R2, calib.P2, size);

  // The rectified rig: both views are now ideal pinholes with the rectified
  // projections; the right camera sits at -P2(0,3)/f along the rectified +x.
  StereoCalib& c = out.calib;
  c.image_width = calib.image_width;
  c.image_height = calib.image_height;
  c.K1 = calib.P1.get_minor<3, 3>(0, 0);
  // Equal to K1 unless the rectification kept a principal point offset (doffs != 0).
  c.K2 = calib.P2.get_minor<3, 3>(0, 0);
  c.D1 = cv::Mat::zeros(1, 5, CV_64F);
  c.D2 = cv::Mat::zeros(1, 5, CV_64F);
  c.R = cv::Matx33d::eye();
  c.T = cv::Vec3d(-calib.baseline(), 0, 0);
  c.R1 = c.R2 = cv::Matx33d::eye();
  c.P1 = calib.P1;
  c.P2 = calib.P2;
  c.Q = calib.Q;
  // Camera height is a property of the optical centre, which rectification keeps.
  c.camera_height = calib.camera_height;
  if (calib.floor_plane) {
    // X_rect = R1 X_orig, so n_rect = R1 n and the offset d is unchanged.
    const cv::Vec4d& p = *calib.floor_plane;
    const cv::Vec3d n = calib.R1 * cv::Vec3d(p[0], p[1], p[2]);
    c.floor_plane = cv::Vec4d(n[0], n[1], n[2], p[3]);
  }
  return out;
}

}  // namespace stepover
