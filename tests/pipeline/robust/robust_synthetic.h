#pragma once
// Exact disparity maps of a floor and axis-aligned boxes (floor frame), ray-cast in closed
// form, for the robust stages' unit tests: no renderer, no matcher.
#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/core.hpp>

#include "core/calib.h"
#include "core/geometry.h"

namespace stepover::pipeline::testing {

struct SynthBox {
  double x, y, lx, ly, h;  // centre (floor frame), size along X and Y, height
};

struct SynthRig {
  StereoCalib calib = MakeParallelRig(640, 480, 600, 600, 319.5, 239.5, 0.06);
  Plane floor;  // in the left camera frame
  FloorFrame frame;
  SynthRig(double height = 0.5, double pitch_deg = 30, double roll_deg = 0) {
    const double p = pitch_deg * 3.14159265358979323846 / 180, r = roll_deg * 3.14159265358979323846 / 180;
    Eigen::Vector3d up(0, -std::cos(p), -std::sin(p));
    up = Eigen::AngleAxisd(r, Eigen::Vector3d::UnitZ()) * up;
    floor.n = up;
    floor.d = height;
    frame = MakeFloorFrame(floor);
  }
  // Disparity (CV_32F, inf where the ray meets nothing within 20 m); `box_mask` (optional)
  // 255 where a box is hit.
  cv::Mat Disparity(const std::vector<SynthBox>& boxes, cv::Mat* box_mask = nullptr) const {
    const float inf = std::numeric_limits<float>::infinity();
    cv::Mat d(480, 640, CV_32F, cv::Scalar(inf));
    if (box_mask) *box_mask = cv::Mat::zeros(480, 640, CV_8U);
    const Eigen::Vector3d o = frame.FromCamera(Eigen::Vector3d::Zero());
    for (int v = 0; v < 480; ++v)
      for (int u = 0; u < 640; ++u) {
        const Eigen::Vector3d ray_cam((u - 319.5) / 600, (v - 239.5) / 600, 1.0);
        const Eigen::Vector3d dir = frame.R * ray_cam;  // floor frame; its z = depth per unit t
        double best = 20.0 / 1.0;
        bool box = false;
        if (dir.z() < 0) best = std::min(best, -o.z() / dir.z());
        for (const SynthBox& b : boxes) {
          const double lo[3] = {b.x - b.lx / 2, b.y - b.ly / 2, 0}, hi[3] = {b.x + b.lx / 2, b.y + b.ly / 2, b.h};
          double t0 = 0, t1 = 1e9;
          for (int k = 0; k < 3; ++k) {
            if (std::abs(dir[k]) < 1e-12) {
              if (o[k] < lo[k] || o[k] > hi[k]) t0 = 1e9;
              continue;
            }
            double a = (lo[k] - o[k]) / dir[k], c = (hi[k] - o[k]) / dir[k];
            if (a > c) std::swap(a, c);
            t0 = std::max(t0, a), t1 = std::min(t1, c);
          }
          if (t0 <= t1 && t0 < best) best = t0, box = true;
        }
        if (best >= 20.0) continue;
        const double z = best;  // ray_cam has unit z: t is the depth
        d.at<float>(v, u) = static_cast<float>(600 * 0.06 / z);
        if (box && box_mask) box_mask->at<uchar>(v, u) = 255;
      }
    return d;
  }
};

}  // namespace stepover::pipeline::testing
