#pragma once
// What both methods return (contract's measurement.json), with each stage's figures
// and milliseconds. Images that the evaluation needs ride along, unserialised.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/decision.h"

namespace stepover::pipeline {

struct StageReport {
  std::string name;        // "segmentation", "sparse_matching", ...
  double ms = 0;           // wall time of the stage
  nlohmann::json figures;  // counts, residuals, ... (an object)
};

struct Obstacle {
  double length = 0, width = 0, height = 0;  // metres, length >= width
  std::optional<double> sigma_length, sigma_width, sigma_height;  // 1-sigma, where the method gives one
  std::array<Eigen::Vector3d, 4> footprint_floor;  // corners on the floor, floor frame (core/geometry.h FloorFrame)
  double distance = 0;            // ahead of the camera along the walk to the nearest face (m)
  double extent_along_walk = 0;   // footprint extent along the walking direction (m)
  Decision decision;
};

struct Measurement {
  std::string method;                // "paper" or "robust"
  std::vector<Obstacle> obstacles;   // nearest first; empty with `reason` when none
  std::string reason;                // why there is no obstacle (or "" when there is)
  std::vector<StageReport> stages;   // in execution order
  double total_ms = 0;
  // Unserialised by-products for evaluation and --debug.
  cv::Mat mask;            // CV_8U 255 = obstacle (rectified left frame)
  cv::Mat disparity;       // CV_32F dense disparity of the obstacle (inf = none)

  const StageReport* Stage(const std::string& name) const;
  nlohmann::json ToJson() const;
};

// Writes measurement.json atomically.
void WriteMeasurement(const std::string& path, const Measurement& m);

}  // namespace stepover::pipeline
