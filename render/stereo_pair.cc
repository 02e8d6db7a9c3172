#include "render/stereo_pair.h"

#include <chrono>
#include <filesystem>
#include <memory>

#include <tbb/task_group.h>

#include "core/atomic_file.h"
#include "core/image_io.h"
#include "core/progress.h"
#include "render/embree_scene.h"
#include "render/ground_truth.h"
#include "render/renderer.h"
#include "render/sensor.h"

namespace stepover::render {

StereoPair RenderStereoPair(const Scene& scene, const RenderOptions& options) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  const EmbreeScene embree(scene);
  const Renderer renderer(scene, embree);
  std::unique_ptr<Progress> progress;
  if (options.progress) progress = std::make_unique<Progress>("render " + scene.name, 2L * renderer.TileCount(), "tiles");

  const Pose left_pose = scene.camera.LeftPose(), right_pose = scene.camera.RightPose();
  EyeImages left = renderer.RenderEye(left_pose, 0, &right_pose, progress.get());
  EyeImages right = renderer.RenderEye(right_pose, 1, nullptr, progress.get());
  if (progress) progress->Finish();

  StereoPair pair;
  pair.radiance_left = left.radiance;
  pair.radiance_right = right.radiance;
  pair.left = ApplySensor(left.radiance, scene.sensor, scene.seed, 0);
  pair.right = ApplySensor(right.radiance, scene.sensor, scene.seed, 1);
  pair.depth_left = left.depth;
  pair.depth_right = right.depth;
  pair.mask_left = left.mask;
  pair.mask_right = right.mask;
  // Both views share f and the baseline; the right view's disparity is that of its own pixels.
  pair.disp0 = DisparityFromDepth(left.depth, scene.camera.fx, scene.camera.baseline);
  pair.disp1 = DisparityFromDepth(right.depth, scene.camera.fx, scene.camera.baseline);
  pair.occlusion_left = left.occlusion;
  pair.calib_true = SceneCalib(scene);
  PriorDraw draw;
  pair.calib = BelievedCalib(scene, pair.calib_true, &draw);
  pair.truth = TruthJson(scene, pair.calib_true);
  if (scene.prior.Perturbs()) AddCalibTruth(pair.truth, pair.calib_true, draw);
  pair.truth["ndisp"] = NdispFor(pair.disp0, pair.disp1);
  pair.render_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  pair.truth["render"] = {{"primary_rays", left.primary_rays + right.primary_rays},
                          {"shadow_rays", left.shadow_rays + right.shadow_rays},
                          {"occlusion_rays", left.occlusion_rays}};
  return pair;
}

void WriteStereoPair(const std::string& dir, const StereoPair& pair) {
  MakeDirs(dir);
  const std::string d = dir + "/";
  // A folder rendered before is incomplete until the new truth.json: a write that fails
  // half-way (a full disk) must not leave the old one beside a mix of old and new files.
  std::error_code ec;
  std::filesystem::remove(d + "truth.json", ec);
  // The files are independent of each other: encoded and written as tasks, so that a
  // pair's writing (its PNG and EXR encoders, a third of a dataset's CPU) runs on every
  // core, beside other pairs' renders. Each is atomic on its own; an error in any one
  // reaches the caller from wait(), after the others finished.
  const int ndisp = pair.truth.value("ndisp", 256);
  tbb::task_group writes;
  writes.run([&] { WriteImageAtomic(d + "left.png", pair.left); });
  writes.run([&] { WriteImageAtomic(d + "right.png", pair.right); });
  writes.run([&] { WriteExrDepth(d + "depth_left.exr", pair.depth_left); });
  writes.run([&] { WriteExrDepth(d + "depth_right.exr", pair.depth_right); });
  writes.run([&] {
    WritePfm(d + "disp0.pfm", pair.disp0);
    WritePfm(d + "disp1.pfm", pair.disp1);
  });
  writes.run([&] {
    WriteImageAtomic(d + "mask_left.png", pair.mask_left);
    WriteImageAtomic(d + "mask_right.png", pair.mask_right);
    WriteImageAtomic(d + "occlusion_left.png", pair.occlusion_left);
  });
  WriteCalibYml(d + "calib.yml", pair.calib);
  WriteCalibTxt(d + "calib.txt", pair.calib, ndisp);
  writes.wait();
  // The robot's own parameters (an input of `measure`, not ground truth).
  if (pair.truth.contains("scene") && pair.truth["scene"].contains("robot"))
    WriteFileAtomic(d + "robot.json", pair.truth["scene"]["robot"].dump(2) + "\n");
  // Last: its presence marks a complete folder.
  WriteFileAtomic(d + "truth.json", pair.truth.dump(2) + "\n");
}

}  // namespace stepover::render
