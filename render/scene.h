#pragma once
// The scene file of the contract (JSON): strict parsing with defaults for every
// optional key. Errors name the file, the key path (e.g. `boxes[0].colour`) and the
// expectation (InputError, exit 2).
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>
#include <opencv2/core.hpp>

#include "core/decision.h"
#include "core/geometry.h"

namespace stepover::render {

struct Texture {
  enum class Type { kNone, kChecker, kNoise, kTiles, kWood, kImage };
  Type type = Type::kNone;
  double scale = 0.1;     // period in metres
  double contrast = 0.5;  // modulation depth in [0, 1]: colour * (1 - contrast/2 ... 1 + contrast/2)
  double rotation = 0.0;  // degrees, turns the pattern in its surface
  std::string path;       // image: as written in the file
  std::string resolved_path;  // image: absolute path (relative to the scene file)
  cv::Mat image;          // image: linear RGB, CV_32FC3, loaded at parse time
};

struct Material {
  cv::Vec3d color{0.5, 0.5, 0.5};  // linear albedo in [0, 1], RGB
  Texture texture;
};

struct CameraSpec {
  int width = 640, height = 480;
  double fx = 600.0, fy = 600.0, cx = 319.5, cy = 239.5;
  double baseline = 0.06;
  Eigen::Vector3d position{0.0, 0.0, 0.40};  // left optical centre, world
  double yaw = 0.0, pitch = 30.0, roll = 0.0;  // degrees
  Pose LeftPose() const;   // camera-to-world of the left camera
  Pose RightPose() const;  // `baseline` along the left camera's +x
};

struct FloorSpec {
  double size_x = 6.0, size_y = 6.0;  // metres, centred on the world origin... see `center`
  Eigen::Vector2d center{0.0, 0.0};
  Material material;
};

struct BoxSpec {
  double length = 0.1, width = 0.05, height = 0.1;  // along the box's own x, y, z
  Eigen::Vector2d position{0.5, 0.0};               // footprint centre on the floor
  double yaw = 0.0;                                 // degrees about world Z
  Material material;
  Box AsBox() const { return Box{position.x(), position.y(), yaw, length, width, height}; }
};

struct SunSpec {
  double azimuth = 135.0;    // degrees about world Z from +X, direction *towards* the sun
  double elevation = 50.0;   // degrees above the horizon
  double irradiance = 3.0;   // linear
  cv::Vec3d color{1.0, 0.97, 0.92};
  double angular_diameter = 0.5;  // degrees; > 0 gives soft shadows
  Eigen::Vector3d Direction() const;  // unit vector towards the sun, world
};

struct AmbientSpec {
  double radiance = 0.25;
  cv::Vec3d color{0.9, 0.95, 1.0};
};

struct SensorSpec {
  double exposure = 1.0;
  int bit_depth = 8;            // 8..16
  double read_sigma = 1.0;      // grey levels of the output bit depth, linear domain
  double full_well = 6000.0;    // electrons at saturation; 0 = no shot noise
  double blur_sigma = 0.0;      // pixels, on the radiance
  std::string gamma = "srgb";   // "srgb" or "linear"
  int jpeg_quality = 0;         // 0 = lossless PNG
  double right_gain = 1.0;
};

struct RenderSpec {
  int spp = 4;         // stratified jittered samples per pixel (rounded up to a square)
  int shadow_rays = 4; // sun samples per shading point (1 when angular_diameter = 0)
  int tile = 16;       // tile edge in pixels
};

// What the robot believes about its rig, with error (contract: scene key `prior`): the
// sigmas of the errors drawn, with the scene's seed, into calib.yml's camera_height and
// floor_plane (and K/P/Q/T when focal or baseline sigmas are set). The images and all
// ground truth use the true rig.
struct PriorSpec {
  double camera_height_sigma = 0;  // m
  double pitch_sigma = 0;          // degrees
  double roll_sigma = 0;           // degrees
  double focal_sigma_rel = 0;      // relative (0.01 = 1 %), fx and fy together
  double baseline_sigma_rel = 0;   // relative
  bool Perturbs() const {
    return camera_height_sigma > 0 || pitch_sigma > 0 || roll_sigma > 0 || focal_sigma_rel > 0 ||
           baseline_sigma_rel > 0;
  }
  bool PerturbsRig() const { return focal_sigma_rel > 0 || baseline_sigma_rel > 0; }
};

struct Scene {
  std::string name = "scene";
  uint64_t seed = 0;
  CameraSpec camera;
  FloorSpec floor;
  std::vector<BoxSpec> boxes;
  SunSpec sun;
  bool has_sun = true;
  AmbientSpec ambient;
  SensorSpec sensor;
  RenderSpec render;
  RobotSpec robot;
  PriorSpec prior;
  bool has_prior = false;   // the file had a `prior` (SceneToJson writes it back only then)
  std::string source_file;  // the file it was read from ("" if built in code)
};

// Parses and validates a scene. `file` names it in errors; `base_dir` resolves
// image texture paths. Throws InputError.
Scene ParseScene(const nlohmann::json& j, const std::string& file, const std::string& base_dir);
// Reads SCENE.json; InputError when unreadable, not JSON, or invalid.
Scene LoadScene(const std::string& path);
// The scene as rendered, every default filled in (truth.json's `scene`).
nlohmann::json SceneToJson(const Scene& scene);

}  // namespace stepover::render
