#include "pipeline/stereo/matching_image.h"

#include <cmath>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace stepover::pipeline {

void MatchingImageOptions::Check() const {
  STEPOVER_CHECK_GE(normalise_sigma, 0);
  STEPOVER_CHECK_GT(normalise_floor, 0);
  STEPOVER_CHECK_GE(smooth_sigma, 0);
}

namespace {
// The projection over `area` (the whole image where it is empty), 0 elsewhere.
cv::Mat Project(const cv::Mat& bgr, const cv::Vec3d& w, cv::Rect area) {
  const cv::Rect image(0, 0, bgr.cols, bgr.rows);
  area = area.empty() ? image : area & image;
  cv::Mat f = area == image ? cv::Mat(bgr.size(), CV_32F) : cv::Mat::zeros(bgr.size(), CV_32F);
  for (int y = area.y; y < area.br().y; ++y) {
    const cv::Vec3b* p = bgr.ptr<cv::Vec3b>(y);
    float* o = f.ptr<float>(y);
    for (int x = area.x; x < area.br().x; ++x)
      o[x] = static_cast<float>(w[0] * p[x][0] + w[1] * p[x][1] + w[2] * p[x][2]);
  }
  return f;
}

cv::Mat To8u(const cv::Mat& f, double sigma, double floor_sd) {
  cv::Mat out;
  if (sigma <= 0) {
    f.convertTo(out, CV_8U);  // saturating
    return out;
  }
  cv::Mat mu, sq, hp;
  cv::GaussianBlur(f, mu, cv::Size(), sigma);
  hp = f - mu;
  cv::GaussianBlur(hp.mul(hp), sq, cv::Size(), sigma);
  cv::sqrt(sq, sq);
  sq += floor_sd;
  cv::Mat n = hp / sq;  // about unit variance
  n.convertTo(out, CV_8U, 40.0, 128.0);
  return out;
}
}  // namespace

MatchingImages MakeMatchingImages(const cv::Mat& left, const cv::Mat& right, const cv::Mat& mask,
                                  const MatchingImageOptions& o, const MatchingAreas& areas) {
  o.Check();
  STEPOVER_CHECK(left.type() == CV_8UC3 && right.type() == CV_8UC3);
  MatchingImages m;
  if (o.grey == MatchingImageOptions::Grey::kPrincipal && !mask.empty() && cv::countNonZero(mask) > 10) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    long n = 0;
    const cv::Rect mb = cv::boundingRect(mask);  // the mask's pixels, in the same order
    for (int y = mb.y; y < mb.br().y; ++y)
      for (int x = mb.x; x < mb.br().x; ++x) {
        if (!mask.at<uchar>(y, x)) continue;
        const cv::Vec3b p = left.at<cv::Vec3b>(y, x);
        const Eigen::Vector3d v(p[0], p[1], p[2]);
        mean += v;
        cov += v * v.transpose();
        ++n;
      }
    mean /= static_cast<double>(n);
    cov = cov / static_cast<double>(n) - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    Eigen::Vector3d a = es.eigenvectors().col(2);  // largest eigenvalue
    if (a.sum() < 0) a = -a;                        // brighter = larger
    // Unit-gain axis: weights summing to 1 keep grey levels in about [0, 255].
    const double s = a.cwiseAbs().sum();
    if (s > 1e-9 && a.allFinite()) m.axis = cv::Vec3d(a[0] / s, a[1] / s, a[2] / s);
  }
  // Projected where the images are read: the correlation areas, widened by the
  // smoothing's reach (so that it sees the projection around them), and SIFT's areas; all
  // of it where SIFT's input is normalised (a blur over the whole image).
  const int blur_reach = o.smooth_sigma > 0 ? static_cast<int>(std::ceil(4 * o.smooth_sigma)) + 2 : 0;
  auto wide = [&](const cv::Rect& r, const cv::Mat& img) {
    const cv::Rect a = AreaIn(r, img.size());
    return cv::Rect(a.x - blur_reach, a.y - blur_reach, a.width + 2 * blur_reach, a.height + 2 * blur_reach);
  };
  const bool everywhere = o.normalise_sigma > 0;
  m.left = Project(left, m.axis,
                   everywhere ? cv::Rect() : wide(areas.left, left) | AreaIn(areas.left_8u, left.size()));
  m.right = Project(right, m.axis,
                    everywhere ? cv::Rect() : wide(areas.right, right) | AreaIn(areas.right_8u, right.size()));
  m.left_8u = To8u(m.left, o.normalise_sigma, o.normalise_floor);
  m.right_8u = To8u(m.right, o.normalise_sigma, o.normalise_floor);
  if (o.smooth_sigma > 0) {
    // Within each area only; the filter reads the pixels around it (the image's own, its
    // edge replicated), so there each pixel is the whole image's smoothed value.
    auto smooth = [&](cv::Mat& img, const cv::Rect& area) {
      const cv::Rect a = AreaIn(area, img.size());
      if (a.empty()) return;
      cv::Mat s;
      cv::GaussianBlur(img(a), s, cv::Size(), o.smooth_sigma, o.smooth_sigma, cv::BORDER_REPLICATE);
      s.copyTo(img(a));
    };
    smooth(m.left, areas.left);
    smooth(m.right, areas.right);
  }
  return m;
}

}  // namespace stepover::pipeline
