#pragma once
// The stereo calibration of the contract (calib.yml, OpenCV FileStorage) and its
// Middlebury form (calib.txt). Disparity convention everywhere: d = x_left - x_right > 0.
#include <optional>
#include <string>

#include <opencv2/core.hpp>

namespace stepover {

struct StereoCalib {
  int image_width = 0;
  int image_height = 0;
  cv::Matx33d K1 = cv::Matx33d::eye(), K2 = cv::Matx33d::eye();
  cv::Mat D1 = cv::Mat::zeros(1, 5, CV_64F), D2 = cv::Mat::zeros(1, 5, CV_64F);
  // X_right = R * X_left + T (OpenCV stereoCalibrate's convention), T in metres.
  cv::Matx33d R = cv::Matx33d::eye();
  cv::Vec3d T{0, 0, 0};
  cv::Matx33d R1 = cv::Matx33d::eye(), R2 = cv::Matx33d::eye();
  cv::Matx34d P1, P2;
  cv::Matx44d Q;
  // Known for rendered pairs (and for a real rig whose mounting is measured).
  std::optional<double> camera_height;  // metres above the floor, of the left camera
  // [nx, ny, nz, d] in the (rectified) left camera frame: n unit, pointing up, n.X + d = 0.
  std::optional<cv::Vec4d> floor_plane;
  // Where known, the 1-sigma of that belief (a robot's kinematics and calibration are
  // known to some accuracy): camera_height_sigma (m), pitch_sigma and roll_sigma (deg),
  // focal_sigma_rel and baseline_sigma_rel (relative).
  std::optional<double> camera_height_sigma, pitch_sigma, roll_sigma, focal_sigma_rel, baseline_sigma_rel;

  // Rectified focal length (P1(0,0)), principal point, baseline (metres, > 0).
  double f() const { return P1(0, 0); }
  double cx() const { return P1(0, 2); }
  double cy() const { return P1(1, 2); }
  double cx_right() const { return P2(0, 2); }
  double baseline() const { return -P2(0, 3) / P2(0, 0); }
  // Middlebury's doffs: x-difference of the principal points of the rectified views.
  double doffs() const { return cx_right() - cx(); }
  // True when the images are already rectified: R1 = R2 = I and no distortion.
  bool IsRectified(double tol = 1e-9) const;
  // Depth (m) of a rectified left pixel with disparity d: Z = f B / (d + doffs).
  double DepthFromDisparity(double d) const { return f() * baseline() / (d + doffs()); }
};

// An ideal rectified parallel rig: both cameras K, the right one `baseline` metres
// along the left camera's +x. Fills R, T, R1, R2, P1, P2, Q consistently with
// cv::stereoRectify's conventions.
StereoCalib MakeParallelRig(int width, int height, double fx, double fy, double cx, double cy, double baseline);

// Reads calib.yml; InputError naming the file and the missing/malformed key.
StereoCalib ReadCalibYml(const std::string& path);
// Writes calib.yml atomically (every key of the contract, camera_height/floor_plane when set).
void WriteCalibYml(const std::string& path, const StereoCalib& calib);
// Writes Middlebury calib.txt (cam0, cam1, doffs, baseline in mm, width, height, ndisp).
void WriteCalibTxt(const std::string& path, const StereoCalib& calib, int ndisp);

}  // namespace stepover
