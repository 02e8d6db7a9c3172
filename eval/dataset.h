#pragma once
// `stepover dataset`: renders every scene of a sweep (or of one shard of it) into
// DIR/<scene name>/ (the contract's folder), resumably, with a SHA-256 manifest and,
// on request, the KITTI stereo layout.
//
// Completeness: a scene folder is complete when its `checksums.sha256` (sha256sum
// format, written last, after truth.json) lists every expected file and every file
// still hashes to it. Anything else is partial and rendered again. Every file is
// written atomically, so an interrupted run never leaves a half-written file behind.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "eval/sweep.h"
#include "render/stereo_pair.h"

namespace stepover::eval {

struct DatasetOptions {
  std::string out_dir;    // the dataset folder (created)
  Shard shard;            // which scenes this process renders
  bool kitti = false;     // also write DIR/kitti/{image_2,image_3,disp_occ_0,disp_noc_0}/NNNNNN_10.png
  bool progress = true;   // progress on stderr
  void Check() const;
};

struct DatasetResult {
  int scenes_total = 0;   // scenes of the sweep
  int scenes_shard = 0;   // scenes of this shard
  int rendered = 0;       // rendered now (new or partial)
  int redone = 0;         // of those, partial folders found and redone
  int skipped = 0;        // complete and verified
  std::vector<std::string> rendered_names;
  double wall_ms = 0;
  double render_ms = 0;   // summed over the rendered pairs
};

DatasetResult GenerateDataset(const Sweep& sweep, const DatasetOptions& options);

// The file name of the per-scene checksum list.
inline constexpr const char* kChecksumFile = "checksums.sha256";
// The contract's files of a rendered folder.
const std::vector<std::string>& PairFiles();
// The KITTI files of scene `index`, relative to the dataset folder.
std::vector<std::string> KittiFiles(int index);

// One scene of a dataset folder, held by a process that checks, writes or reads it: an
// exclusive flock on DIR/.locks/<name>.lock for the object's life. Two processes on one
// folder (a second run, two shards given the same index, a dataset and an eval
// --dataset) then never write a scene at the same time, nor read one being rewritten:
// the second waits, then finds the scene complete. A read-only folder takes no lock
// (nobody can write it).
class SceneLock {
 public:
  SceneLock(const std::string& dataset_dir, const std::string& name);
  ~SceneLock();
  SceneLock(const SceneLock&) = delete;
  SceneLock& operator=(const SceneLock&) = delete;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// True when DIR/<name> is complete (see above); with `kitti`, its KITTI files too.
bool SceneComplete(const std::string& dataset_dir, const std::string& name, int index, bool kitti);
// Writes the scene folder (and the KITTI files), then its checksum file.
void WriteScene(const std::string& dataset_dir, const SweepItem& item, const render::StereoPair& pair, bool kitti);
// Rewrites DIR/manifest.json from the checksum files of the complete scenes found
// (each shard does this at its end, holding an flock on DIR/.manifest.lock, so the last
// one to finish sees every scene). A scene is listed when its checksum file is there
// and every file it lists exists. Returns the names of the missing scenes.
std::vector<std::string> WriteManifest(const std::string& dataset_dir, const Sweep& sweep, bool kitti);

// eval --dataset's access to one scene, under its SceneLock: the complete scene read
// back into `pair` (returns true), else `render()`'s pair, written into the dataset
// (false). A scene that passes the check but cannot be read back (a file vanished or
// changed in between) is rendered again, with a line on stderr.
bool LoadOrAddScene(const std::string& dataset_dir, const SweepItem& item, bool kitti,
                    const std::function<render::StereoPair()>& render, render::StereoPair* pair);

// KITTI disparity PNG: uint16, value = round(d * 256), 0 = invalid (inf, NaN, d <= 0).
cv::Mat KittiDisparity(const cv::Mat& disp);
// Back to float disparity with inf for invalid pixels.
cv::Mat KittiDisparityToFloat(const cv::Mat& png16);

// Loads a complete rendered folder back into a StereoPair (images, calib, masks,
// disparity, depth, truth); InputError when a file is missing.
render::StereoPair LoadPairFolder(const std::string& dir);

}  // namespace stepover::eval
