#include "render/ground_truth.h"

#include <cmath>
#include <limits>

#include "core/decision.h"
#include "core/geometry.h"
#include "render/random.h"
#include "render/simd.h"

namespace stepover::render {

namespace {
// One row: d = f B / Z in double for finite Z > 0 (inf and NaN fail both compares), else inf.
STEPOVER_VECTORISE void DisparityRow(int n, double fb, const float* __restrict z, float* __restrict d) {
  constexpr float kMax = std::numeric_limits<float>::max();
  for (int x = 0; x < n; ++x)
    d[x] = ((z[x] > 0) & (z[x] <= kMax)) ? static_cast<float>(fb / static_cast<double>(z[x]))
                                          : std::numeric_limits<float>::infinity();
}
}  // namespace

cv::Mat DisparityFromDepth(const cv::Mat& depth, double f, double baseline) {
  CV_Assert(depth.type() == CV_32FC1);
  cv::Mat disp(depth.size(), CV_32FC1);
  for (int y = 0; y < depth.rows; ++y) DisparityRow(depth.cols, f * baseline, depth.ptr<float>(y), disp.ptr<float>(y));
  return disp;
}

StereoCalib SceneCalib(const Scene& scene) {
  const CameraSpec& c = scene.camera;
  StereoCalib calib = MakeParallelRig(c.width, c.height, c.fx, c.fy, c.cx, c.cy, c.baseline);
  const Pose left = c.LeftPose();
  calib.camera_height = left.t.z();
  const Plane floor = FloorInCamera(left);
  calib.floor_plane = cv::Vec4d(floor.n.x(), floor.n.y(), floor.n.z(), floor.d);
  return calib;
}

namespace {
// The prior's random stream (its own domain: no other use of the scene's seed shares it).
constexpr uint64_t kPriorStream = 0x9a10c;
}  // namespace

StereoCalib BelievedCalib(const Scene& scene, const StereoCalib& truth, PriorDraw* draw_out) {
  const PriorSpec& p = scene.prior;
  PriorDraw draw;
  if (!p.Perturbs()) {
    if (draw_out) *draw_out = draw;
    StereoCalib exact = truth;
    if (scene.has_prior) {  // a stated prior of 0: the robot knows its rig exactly, and says so
      exact.camera_height_sigma = 0.0;
      exact.pitch_sigma = 0.0;
      exact.roll_sigma = 0.0;
    }
    return exact;
  }
  // One normal per quantity, always drawn in this order, so one sigma's value never
  // shifts another's draw.
  RandomStream rng(scene.seed, kPriorStream);
  double g[6];
  rng.Normal2(&g[0], &g[1]);
  rng.Normal2(&g[2], &g[3]);
  rng.Normal2(&g[4], &g[5]);
  draw.camera_height = p.camera_height_sigma * g[0];
  draw.pitch = p.pitch_sigma * g[1];
  draw.roll = p.roll_sigma * g[2];
  draw.focal_rel = p.focal_sigma_rel * g[3];
  draw.baseline_rel = p.baseline_sigma_rel * g[4];
  const CameraSpec& c = scene.camera;
  StereoCalib b = truth;
  if (p.PerturbsRig()) {
    const double fs = 1.0 + draw.focal_rel, bs = 1.0 + draw.baseline_rel;
    b = MakeParallelRig(c.width, c.height, c.fx * fs, c.fy * fs, c.cx, c.cy, c.baseline * bs);
  }
  Pose believed;
  believed.R = CameraRotation(c.yaw, c.pitch + draw.pitch, c.roll + draw.roll);
  believed.t = c.position + Eigen::Vector3d(0, 0, draw.camera_height);
  b.camera_height = believed.t.z();
  const Plane floor = FloorInCamera(believed);
  b.floor_plane = cv::Vec4d(floor.n.x(), floor.n.y(), floor.n.z(), floor.d);
  // The robot knows how good its belief is: calib.yml states the prior's sigmas.
  b.camera_height_sigma = p.camera_height_sigma;
  b.pitch_sigma = p.pitch_sigma;
  b.roll_sigma = p.roll_sigma;
  if (p.PerturbsRig()) b.focal_sigma_rel = p.focal_sigma_rel, b.baseline_sigma_rel = p.baseline_sigma_rel;
  if (draw_out) *draw_out = draw;
  return b;
}

void AddCalibTruth(nlohmann::json& truth, const StereoCalib& t, const PriorDraw& draw) {
  const cv::Vec4d fp = *t.floor_plane;
  truth["calib_truth"] = {{"camera_height", *t.camera_height},
                          {"floor_plane_left", {fp[0], fp[1], fp[2], fp[3]}},
                          {"fx", t.K1(0, 0)},
                          {"fy", t.K1(1, 1)},
                          {"baseline", t.baseline()}};
  truth["prior_error"] = {{"camera_height", draw.camera_height}, {"pitch", draw.pitch}, {"roll", draw.roll},
                          {"focal_rel", draw.focal_rel}, {"baseline_rel", draw.baseline_rel}};
}

int NdispFor(const cv::Mat& disp0, const cv::Mat& disp1) {
  double mx = 0;
  for (const cv::Mat* m : {&disp0, &disp1})
    for (int y = 0; y < m->rows; ++y)
      for (int x = 0; x < m->cols; ++x) {
        const float d = m->at<float>(y, x);
        if (std::isfinite(d) && d > mx) mx = d;
      }
  return std::max(16, 16 * (static_cast<int>(std::floor(mx / 16.0)) + 1));
}

int NearestBox(const Scene& scene) {
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < scene.boxes.size(); ++k) {
    const double d = (scene.boxes[k].position - scene.camera.position.head<2>()).norm();
    if (d < best_d) best_d = d, best = static_cast<int>(k);
  }
  return best;
}

nlohmann::json TruthJson(const Scene& scene, const StereoCalib& calib) {
  using nlohmann::json;
  json t;
  t["scene"] = SceneToJson(scene);
  const Pose left = scene.camera.LeftPose();
  // Unit vector of the walking direction (world +X), for distance_ahead.
  json boxes = json::array();
  for (size_t k = 0; k < scene.boxes.size(); ++k) {
    const BoxSpec& b = scene.boxes[k];
    const Box box = b.AsBox();
    json jb;
    jb["id"] = k + 1;
    jb["length"] = box.length();
    jb["width"] = box.width();
    jb["height"] = box.height();
    jb["center"] = {b.position.x(), b.position.y(), b.height / 2};
    // The yaw of the length axis: the box's own x, or its y when that side is longer.
    double yaw = b.length >= b.width ? b.yaw : b.yaw + 90.0;
    yaw = std::fmod(yaw, 180.0);
    if (yaw <= -90.0) yaw += 180.0;
    if (yaw > 90.0) yaw -= 180.0;
    jb["yaw"] = yaw;
    json cw = json::array(), cl = json::array();
    double ahead = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& c : box.Corners()) {
      cw.push_back({c.x(), c.y(), c.z()});
      const Eigen::Vector3d q = left.ToCamera(c);
      cl.push_back({q.x(), q.y(), q.z()});
      ahead = std::min(ahead, c.x() - scene.camera.position.x());
    }
    jb["corners_world"] = cw;
    jb["corners_left"] = cl;
    jb["extent_along_walk"] = box.ExtentAlongX();
    jb["distance_ahead"] = ahead;  // from the camera to the nearest footprint corner, along world X
    boxes.push_back(jb);
  }
  t["boxes"] = boxes;
  const cv::Vec4d fp = *calib.floor_plane;
  t["floor_plane_left"] = {fp[0], fp[1], fp[2], fp[3]};
  t["camera_height"] = *calib.camera_height;
  const int nearest = NearestBox(scene);
  Decision d;
  if (nearest < 0) {
    d.crossable = true;  // nothing to step over
  } else {
    const Box box = scene.boxes[nearest].AsBox();
    d = Decide(scene.robot, box.height(), box.ExtentAlongX());
  }
  t["decision"] = {{"crossable", d.crossable}, {"step_height", d.step_height}, {"step_length", d.step_length}};
  t["nearest_box"] = nearest;  // index into boxes (-1: none)
  t["baseline"] = scene.camera.baseline;
  return t;
}

}  // namespace stepover::render
