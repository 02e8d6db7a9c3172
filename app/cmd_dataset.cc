// stepover dataset SWEEP.json --out DIR [--shard K/N] [--shards N] [--kitti]: renders
// every scene of a sweep (or one shard of it) resumably, with a SHA-256 manifest
// (eval/dataset.h). Runs unchanged as a Slurm array job or a Kubernetes indexed job.
#include <cstdio>
#include <memory>
#include <string>

#include "app/command.h"
#include "core/progress.h"
#include "core/threads.h"
#include "eval/dataset.h"
#include "eval/sweep.h"

namespace stepover::app {
namespace {

CommandRegistrar reg("dataset", "Render every scene of a sweep into a dataset folder (resumable, sharded, SHA-256 manifest)",
                     [](CLI::App& sub) -> Runner {
  struct Args {
    std::string sweep, out, shard;
    int shards = 0, threads = 0;
    bool kitti = false, quiet = false;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("SWEEP", a->sweep, "Sweep file (JSON, contract 'Sweep file')")->required();
  sub.add_option("--out", a->out, "Dataset folder: one sub-folder per scene, manifest.json")->required();
  sub.add_option("--shard", a->shard,
                 "Render shard K of N (K/N, 0 <= K < N; scenes with index % N == K). Default: SLURM_ARRAY_TASK_ID of "
                 "SLURM_ARRAY_TASK_COUNT, or JOB_COMPLETION_INDEX of --shards, else everything");
  sub.add_option("--shards", a->shards, "Number of shards when JOB_COMPLETION_INDEX (Kubernetes indexed job) is set")
      ->check(CLI::PositiveNumber);
  sub.add_flag("--kitti", a->kitti,
               "Also write DIR/kitti/{image_2,image_3,disp_occ_0,disp_noc_0}/NNNNNN_10.png (disparity PNG16 = d*256, 0 "
               "invalid)");
  sub.add_flag("--quiet", a->quiet, "No progress on stderr");
  AddThreadsOption(sub, a->threads);
  return [a]() {
    ThreadLimit limit(a->threads);
    if (a->quiet) Progress::SetGloballyEnabled(false);
    const eval::Sweep sweep = eval::LoadSweep(a->sweep);
    eval::DatasetOptions o;
    o.out_dir = a->out;
    o.shard = eval::ResolveShard(a->shard, a->shards);
    o.kitti = a->kitti;
    o.progress = !a->quiet;
    const eval::DatasetResult r = eval::GenerateDataset(sweep, o);
    std::fprintf(stderr,
                 "dataset %s: shard %d/%d (%s): %d of %d scenes; rendered %d (%d partial redone), skipped %d complete; "
                 "%.1f s\n",
                 sweep.name.c_str(), o.shard.index, o.shard.count, o.shard.source.c_str(), r.scenes_shard,
                 r.scenes_total, r.rendered, r.redone, r.skipped, r.wall_ms / 1000.0);
    return 0;
  };
});

}  // namespace
}  // namespace stepover::app
