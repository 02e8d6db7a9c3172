// stepover measure DIR [--method paper|robust] [--out FILE] [--debug DIR] [--robot FILE]:
// measures the obstacle in a stereo pair (contract: measurement.json).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "app/command.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json.h"
#include "core/robot.h"
#include "core/threads.h"
#include "pipeline/measurement.h"
#include "pipeline/paper/paper_debug.h"
#include "pipeline/paper/paper_method.h"
#include "pipeline/robust/robust_debug.h"
#include "pipeline/robust/robust_method.h"
#include "pipeline/stereo_input.h"

namespace stepover::app {
namespace {

struct MeasureArgs {
  std::string dir;
  std::string method = "paper";
  std::string out;
  std::string debug;
  std::string robot;
  int threads = 0;
  bool quiet = false;
};

// Syntax errors (line, column) and unrepresentable numbers as InputError, as for scenes.
nlohmann::json ReadJson(const std::string& path) { return ParseJsonText(ReadFile(path), path); }

// --robot FILE, else DIR/robot.json (a rendered pair has one; a real camera's folder may),
// else the documented defaults (core/decision.h RobotSpec). Never truth.json: no method
// reads ground truth.
RobotSpec LoadRobot(const MeasureArgs& a, std::string* source) {
  std::string path = a.robot;
  if (path.empty()) {
    const std::string beside = (std::filesystem::path(a.dir) / "robot.json").string();
    if (std::filesystem::exists(beside)) path = beside;
  }
  if (path.empty()) {
    *source = "defaults";
    return RobotSpec{};
  }
  *source = path;
  return ParseRobotFile(ReadJson(path), path);
}

CommandRegistrar reg(
    "measure", "Measure the obstacle in a stereo pair (left.png, right.png, calib.yml) and write measurement.json",
    [](CLI::App& sub) -> Runner {
      auto a = std::make_shared<MeasureArgs>();
      sub.add_option("dir", a->dir, "Folder with left.png, right.png, calib.yml (rendered or from a real camera)")
          ->required();
      sub.add_option("--method", a->method, "paper (the paper's pipeline) or robust (floor fit + robust box fit)")
          ->check(CLI::IsMember({"paper", "robust"}));
      sub.add_option("--out", a->out, "Output measurement.json (default: DIR/measurement.json)");
      sub.add_option("--debug", a->debug,
                     "Folder for debug output, either method: overlay_left.png, disparity_color.png, "
                     "disparity.pfm, cloud.ply; the paper's adds its segmented images and matches before/after RANSAC");
      sub.add_option("--robot", a->robot,
                     "Robot JSON (max_step_height, max_step_length, foot_length, clearance; top level or under "
                     "\"robot\"); default: DIR/robot.json, else the defaults max_step_height 0.15, max_step_length 0.30, "
                     "foot_length 0.12, clearance 0.02");
      AddThreadsOption(sub, a->threads);
      sub.add_flag("--quiet", a->quiet, "No summary on stderr");
      return [a]() -> int {
        ThreadLimit limit(a->threads);
        // The robot first: a bad robot file is exit 2 before any image is read.
        std::string robot_source;
        const RobotSpec robot = LoadRobot(*a, &robot_source);
        const pipeline::StereoInput input = pipeline::LoadStereoInput(a->dir);
        pipeline::Measurement m;
        if (a->method == "paper") {
          pipeline::PaperOptions options;
          options.robot = robot;
          pipeline::PaperDetails details;
          m = pipeline::MeasurePaper(input, options, &details);
          if (!a->debug.empty()) pipeline::WritePaperDebug(a->debug, input, details);
        } else {
          pipeline::RobustOptions options;
          options.robot = robot;
          pipeline::RobustDetails details;
          m = pipeline::MeasureRobust(input, options, &details);
          if (!a->debug.empty()) pipeline::WriteRobustDebug(a->debug, input, m, details);
        }
        const std::string out = a->out.empty() ? (std::filesystem::path(a->dir) / "measurement.json").string() : a->out;
        pipeline::WriteMeasurement(out, m);
        if (!a->quiet) {
          if (m.obstacles.empty())
            std::fprintf(stderr, "measure (%s): no obstacle: %s (%.0f ms) -> %s\n", m.method.c_str(),
                         m.reason.c_str(), m.total_ms, out.c_str());
          else
            std::fprintf(stderr,
                         "measure (%s): length %.4f m, width %.4f m, height %.4f m, %s (robot: %s) in %.0f ms -> %s\n",
                         m.method.c_str(), m.obstacles[0].length, m.obstacles[0].width, m.obstacles[0].height,
                         m.obstacles[0].decision.crossable ? "crossable" : "not crossable", robot_source.c_str(),
                         m.total_ms, out.c_str());
        }
        return 0;
      };
    });

}  // namespace
}  // namespace stepover::app
