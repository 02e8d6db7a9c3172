#pragma once
// `stepover dataset`: renders every scene of a sweep (or of one shard of it) into
// DIR/<scene name>/ (the contract's folder), resumably, with a SHA-256 manifest and,
// on request, the KITTI stereo layout.
//
// Completeness: a scene folder is complete when its `checksums.sha256` (sha256sum
// format, written last, after truth.json) lists every expected file and every file
// still hashes to it. Anything else is partial and rendered again. Every file is
// written atomically, so an interrupted run never leaves a half-written file behind.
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

// True when DIR/<name> is complete (see above); with `kitti`, its KITTI files too.
bool SceneComplete(const std::string& dataset_dir, const std::string& name, int index, bool kitti);
// Writes the scene folder (and the KITTI files), then its checksum file.
void WriteScene(const std::string& dataset_dir, const SweepItem& item, const render::StereoPair& pair, bool kitti);
// Rewrites DIR/manifest.json from the checksum files of the complete scenes found
// (each shard does this at its end, holding an flock on DIR/.manifest.lock, so the last
// one to finish sees every scene).
void WriteManifest(const std::string& dataset_dir, const Sweep& sweep, bool kitti);

// KITTI disparity PNG: uint16, value = round(d * 256), 0 = invalid (inf, NaN, d <= 0).
cv::Mat KittiDisparity(const cv::Mat& disp);
// Back to float disparity with inf for invalid pixels.
cv::Mat KittiDisparityToFloat(const cv::Mat& png16);

// Loads a complete rendered folder back into a StereoPair (images, calib, masks,
// disparity, depth, truth); InputError when a file is missing.
render::StereoPair LoadPairFolder(const std::string& dir);

}  // namespace stepover::eval
