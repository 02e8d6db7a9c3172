#pragma once
// Sweep files (contract "Sweep file"): a base scene plus grid and random overrides.
//
// Expansion is a pure function of the sweep file: scene i's name, seed, overrides and
// random draws depend only on the sweep name and (cell, draw), never on the shard or
// the order in which scenes are produced, so any shard renders the same bytes.
//
// Compatible extension (documented in README / report): a grid factor whose values are
// *named levels*, `{"name": "dim", "set": {"lights.sun.irradiance": 0.6, ...}}`, sets
// several scene keys at once; its key is then a factor name (e.g. "lighting"), not a
// scene path. Plain grid values are set at the factor's path as they are. A top-level
// `set` object applies the same overrides to every scene (before the grid's), and
// `description` documents the sweep.
//
// Extensions for sweeps over a space rather than a grid (scenes/sweeps/broad.json):
// - `random.choices`: factor -> list of levels (plain values set at the factor's path,
//   or named levels {"name", "set", optional "ranges" {path: [lo, hi]}, optional
//   "weight"}); each draw picks one level per factor (weighted), applies its `set`, then
//   draws its own ranges. Recorded in runs as the factor (the level's name).
// - `random.require`: constraints a draw must meet, else it is drawn again (attempt 1,
//   2, ... enter the hashes; attempt 0 draws exactly as a sweep without `require`):
//   `boxes_in_view` (px): every box corner projects into both images at least this far
//   inside the border; `max_disparity_frac`: the nearest box corner's disparity is at
//   most this fraction of the image width; `max_attempts` (default 1000).
// - `split`: {"tune": F}: each scene is `tune` (a fraction F of them, by a hash of its
//   seed) or `test`, recorded as the factor `split`: choose parameters on one half,
//   report on the other.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "render/scene.h"

namespace stepover::eval {

struct GridLevel {
  std::string label;  // the level's name (named levels) or its value as text
  nlohmann::json value;  // the factor value recorded in runs (name string or the plain value)
  std::vector<std::pair<std::string, nlohmann::json>> set;  // scene path -> value
};

struct GridFactor {
  std::string name;  // a scene path, or the factor name of named levels
  bool named_levels = false;
  std::vector<GridLevel> levels;
};

struct RandomRange {
  std::string path;
  double lo = 0, hi = 0;
  bool integer = false;  // both bounds written as integers: draw an integer in [lo, hi]
};

// A level of a random choice factor.
struct ChoiceLevel {
  std::string label;
  nlohmann::json value;  // recorded in runs (the name, or the plain value)
  double weight = 1.0;
  std::vector<std::pair<std::string, nlohmann::json>> set;
  std::vector<RandomRange> ranges;  // drawn after the level is chosen
};

struct ChoiceFactor {
  std::string name;  // a factor name (named levels) or a scene path (plain values)
  std::vector<ChoiceLevel> levels;
};

struct SweepRequire {
  double boxes_in_view_px = -1;    // < 0: no constraint
  double max_disparity_frac = 0;   // 0: no constraint
  int max_attempts = 1000;
  bool Any() const { return boxes_in_view_px >= 0 || max_disparity_frac > 0; }
};

struct Sweep {
  std::string name;
  std::string file;       // the sweep file ("" if built in code)
  std::string base_file;  // resolved path of the base scene
  nlohmann::json base;    // the base scene JSON
  // Extension: `set`, overrides applied to every scene before the grid's (path -> value).
  std::vector<std::pair<std::string, nlohmann::json>> fixed;
  std::vector<GridFactor> grid;  // in file order; the last varies fastest
  int random_count = 0;          // draws per cell (0 = none)
  std::vector<RandomRange> ranges;
  std::vector<ChoiceFactor> choices;  // extension: random.choices
  SweepRequire require;               // extension: random.require
  double tune_fraction = -1;          // extension: split.tune (< 0: no split)

  int NumCells() const;
  // The factors recorded per run, in order: grid, choices, ranges, the choices' own
  // ranges (each path once), then `split`.
  std::vector<std::string> FactorNames() const;
  int DrawsPerCell() const { return random_count > 0 ? random_count : 1; }
  int NumScenes() const { return NumCells() * DrawsPerCell(); }
};

// One scene of a sweep.
struct SweepItem {
  int index = 0;  // global, in [0, NumScenes)
  int cell = 0;
  int draw = -1;  // -1 when the sweep has no random draws
  int attempt = 0;  // the draw that met random.require (0 without constraints)
  std::string name;  // "<sweep>_<cell, zero-padded>[_r<draw, zero-padded>]"
  uint64_t seed = 0;
  // Factor name -> recorded value (grid factors, then random paths).
  std::vector<std::pair<std::string, nlohmann::json>> factors;
  // Every scene path the sweep sets for this item -> value.
  std::vector<std::pair<std::string, nlohmann::json>> keys;
  nlohmann::json scene_json;  // base + name + seed + overrides
};

// Parses a sweep file strictly (InputError naming the file, the key and what was
// expected) and loads its base scene (path relative to the sweep file).
Sweep LoadSweep(const std::string& path);
// `j` ordered: the grid factors' order fixes the cell order (the last varies fastest).
Sweep ParseSweep(const nlohmann::ordered_json& j, const std::string& file, const std::string& base_dir);

// 64-bit hash (FNV-1a, then a splitmix64 finaliser) used for names-to-seeds.
uint64_t HashString(const std::string& s);
// The seed of scene (cell, draw) of the sweep named `sweep_name`.
uint64_t SceneSeed(const std::string& sweep_name, int cell, int draw);

// "tune" or "test" for a scene seed under split.tune = `tune_fraction`.
std::string SplitOf(uint64_t seed, double tune_fraction);

// Scene `index` of the sweep (index in [0, NumScenes)).
SweepItem ExpandItem(const Sweep& sweep, int index);
// All scenes, or the scenes of shard k of n (round-robin: index % n == k).
std::vector<SweepItem> ExpandSweep(const Sweep& sweep);
std::vector<int> ShardIndices(int num_scenes, int shard, int num_shards);

// Parses and validates the item's scene (render::ParseScene); errors name the sweep
// file and the scene.
render::Scene BuildScene(const Sweep& sweep, const SweepItem& item);

// Shard selection: "K/N" (0 <= K < N). With `flag` empty: SLURM_ARRAY_TASK_ID
// (minus SLURM_ARRAY_TASK_MIN) of SLURM_ARRAY_TASK_COUNT, else Kubernetes'
// JOB_COMPLETION_INDEX of `num_shards_flag` (--shards N), else 0/1.
struct Shard {
  int index = 0, count = 1;
  std::string source;  // "--shard", "slurm", "kubernetes" or "default"
};
Shard ResolveShard(const std::string& flag, int num_shards_flag);

// Flattens a JSON object to "a.b[0].c" -> scalar pairs (arrays of numbers stay whole).
void FlattenJson(const nlohmann::json& j, const std::string& prefix,
                 std::vector<std::pair<std::string, nlohmann::json>>& out);
// The value at a scene path ("boxes[0].yaw") or null when absent.
nlohmann::json GetJsonPath(const nlohmann::json& j, const std::string& path);

}  // namespace stepover::eval
