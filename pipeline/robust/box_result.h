#pragma once
// What the robust and geometry methods share around the box fit: the evidence of the
// image (views, polygon outlines), and what a fitted box becomes (its mask, the
// Obstacle with its 1-sigma, the crossing decision on its upper bound).
#include <initializer_list>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/calib.h"
#include "core/decision.h"
#include "core/geometry.h"
#include "pipeline/measurement.h"
#include "pipeline/robust/box_edges.h"
#include "pipeline/robust/box_fit.h"

namespace stepover::pipeline {

bool AllFinite(std::initializer_list<double> values);

// Pixel points every `step` px along a closed polygon's edges.
std::vector<Eigen::Vector2d> SamplePolygon(const std::vector<cv::Point2f>& polygon, double step);

// The left (right = false) or right rectified view of the floor frame.
BoxView ViewOf(const FloorFrame& frame, const StereoCalib& calib, bool right, int width, int height);

// The convex hull, in the right image, of a region's pixels moved by their disparities
// (CV_32F, non-finite = none), sampled every 2 px; empty with fewer than 3 pixels.
std::vector<Eigen::Vector2d> RightHullOutline(const cv::Mat& region, const cv::Mat& disparity);

// The fitted box's silhouette in the left image (the convex hull of its projected
// corners); empty when a corner lies behind the camera.
cv::Mat BoxMask(const Box& box, const FloorFrame& frame, const StereoCalib& calib, cv::Size size);

// The obstacle the box describes: dimensions, footprint and distance along the walk
// (floor frame), and the fit's 1-sigma where its covariance is usable.
Obstacle ObstacleFromBox(const BoxFitResult& fit);

// The crossing decision on the obstacle's upper bound: its height and its extent along
// the walk plus `sigmas` times their 1-sigma (where it has one); the "decision" stage.
StageReport DecideOnUpperBound(const RobotSpec& robot, double sigmas, Obstacle* ob);

}  // namespace stepover::pipeline
