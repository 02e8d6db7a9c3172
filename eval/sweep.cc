#include "eval/sweep.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/geometry.h"
#include "core/json.h"

namespace stepover::eval {
namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;
using json = nlohmann::json;

namespace {

uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

int Digits(int n) {
  int d = 1;
  while (n >= 10) n /= 10, ++d;
  return d;
}

std::string ZeroPad(int v, int width) {
  std::string s = std::to_string(v);
  return std::string(width > int(s.size()) ? width - s.size() : 0, '0') + s;
}

std::string LevelLabel(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

// "a.b[0].c" -> {"a", "b", 0, "c"} (indices as numbers).
struct PathToken {
  std::string key;
  int index = -1;
};
bool SplitPath(const std::string& path, std::vector<PathToken>& out) {
  out.clear();
  size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '[') {
      const size_t close = path.find(']', i);
      if (close == std::string::npos || close == i + 1) return false;
      // At most 9 digits: an index that fits an int (no scene array is longer).
      if (close - i - 1 > 9) return false;
      for (size_t k = i + 1; k < close; ++k)
        if (!std::isdigit(static_cast<unsigned char>(path[k]))) return false;
      out.push_back({"", std::atoi(path.substr(i + 1, close - i - 1).c_str())});
      i = close + 1;
      if (i < path.size() && path[i] == '.') ++i;
    } else {
      size_t end = path.find_first_of(".[", i);
      if (end == std::string::npos) end = path.size();
      if (end == i) return false;
      out.push_back({path.substr(i, end - i), -1});
      i = end;
      if (i < path.size() && path[i] == '.') ++i;
    }
  }
  return !out.empty();
}

void CheckName(const std::string& name, const std::string& file) {
  bool ok = !name.empty();
  for (char c : name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) ok = false;
  if (!ok) throw InputError(file, "name", "a non-empty name of letters, digits, '_', '-', '.'");
}

}  // namespace

uint64_t HashString(const std::string& s) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ULL;
  return SplitMix64(h);
}

uint64_t SceneSeed(const std::string& sweep_name, int cell, int draw) {
  // 32 bits keep the seed exact in every JSON reader.
  return HashString(sweep_name + "|seed|" + std::to_string(cell) + "|" + std::to_string(draw)) & 0xffffffffULL;
}

int Sweep::NumCells() const {
  long n = 1;
  for (const auto& f : grid) n *= static_cast<long>(f.levels.size());
  return static_cast<int>(n);
}

json GetJsonPath(const json& j, const std::string& path) {
  std::vector<PathToken> tokens;
  if (!SplitPath(path, tokens)) return nullptr;
  const json* cur = &j;
  for (const auto& t : tokens) {
    if (t.index >= 0) {
      if (!cur->is_array() || t.index >= static_cast<int>(cur->size())) return nullptr;
      cur = &(*cur)[t.index];
    } else {
      if (!cur->is_object() || !cur->contains(t.key)) return nullptr;
      cur = &(*cur)[t.key];
    }
  }
  return *cur;
}

void FlattenJson(const json& j, const std::string& prefix, std::vector<std::pair<std::string, json>>& out) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it)
      FlattenJson(it.value(), prefix.empty() ? it.key() : prefix + "." + it.key(), out);
  } else if (j.is_array()) {
    bool numeric = !j.empty();
    for (const auto& e : j) numeric = numeric && e.is_number();
    if (numeric || j.empty()) {
      out.emplace_back(prefix, j);
    } else {
      for (size_t i = 0; i < j.size(); ++i) FlattenJson(j[i], prefix + "[" + std::to_string(i) + "]", out);
    }
  } else {
    out.emplace_back(prefix, j);
  }
}

Sweep LoadSweep(const std::string& path) {
  const std::string text = ReadFile(path);
  ParseJsonText(text, path);  // syntax errors with line and column
  // Ordered: the file's factor order fixes the cell order (the last varies fastest).
  return ParseSweep(ojson::parse(text), path, fs::path(path).parent_path().string());
}

namespace {
// Extension: random.like names another sweep file (relative to this one) whose random
// draws this sweep shares: its ranges, choices and require, each overridden by this
// file's own (a choice factor by name, a range by path; require as a whole). The count
// is this file's. The draws' seeds come from this sweep's name: new scenes of the same
// space (a CI sweep drawn from the broad one, say).
ojson RandomLike(const ojson& r, const std::string& file, const std::string& base_dir) {
  if (!r.contains("like")) return r;
  if (!r["like"].is_string() || r["like"].get<std::string>().empty())
    throw InputError(file, "random.like", "the path of another sweep file (relative to this one)");
  fs::path like = r["like"].get<std::string>();
  if (like.is_relative()) like = fs::path(base_dir.empty() ? "." : base_dir) / like;
  const std::string lf = like.lexically_normal().string();
  std::error_code ec;
  if (!fs::is_regular_file(lf, ec)) throw InputError(file, "random.like", "an existing sweep file (" + lf + " not found)");
  const std::string text = ReadFile(lf);
  ParseJsonText(text, lf);
  const ojson other = ojson::parse(text);
  if (!other.is_object() || !other.contains("random") || !other["random"].is_object())
    throw InputError(lf, "random", "random draws (the sweep that " + file + " names in random.like)");
  if (other["random"].contains("like"))
    throw InputError(file, "random.like", "a sweep without random.like of its own (" + lf + " has one)");
  ojson out = other["random"];
  out.erase("count");
  for (auto it = r.begin(); it != r.end(); ++it) {
    if (it.key() == "like") continue;
    if ((it.key() == "choices" || it.key() == "ranges") && it.value().is_object() && out.contains(it.key()) &&
        out[it.key()].is_object()) {
      for (auto kv = it.value().begin(); kv != it.value().end(); ++kv) out[it.key()][kv.key()] = kv.value();
    } else {
      out[it.key()] = it.value();
    }
  }
  return out;
}
}  // namespace

Sweep ParseSweep(const ojson& doc, const std::string& file, const std::string& base_dir) {
  Sweep s;
  s.file = file;
  if (!doc.is_object()) throw InputError(file, "", "a JSON object with name, base, grid, random");
  static const std::set<std::string> kKeys = {"name", "base", "set", "grid", "random", "split", "description"};
  for (auto it = doc.begin(); it != doc.end(); ++it)
    if (!kKeys.count(it.key()))
      throw InputError(file, it.key(), "one of name, base, set, grid, random, split, description (unknown key)");
  if (!doc.contains("name") || !doc["name"].is_string()) throw InputError(file, "name", "a string");
  s.name = doc["name"].get<std::string>();
  CheckName(s.name, file);
  if (doc.contains("description") && !doc["description"].is_string())
    throw InputError(file, "description", "a string");
  if (!doc.contains("base") || !doc["base"].is_string() || doc["base"].get<std::string>().empty())
    throw InputError(file, "base", "the path of the base scene file (relative to the sweep file)");
  {
    fs::path base = doc["base"].get<std::string>();
    if (base.is_relative()) base = fs::path(base_dir.empty() ? "." : base_dir) / base;
    s.base_file = base.lexically_normal().string();
    std::error_code ec;
    if (!fs::is_regular_file(s.base_file, ec))
      throw InputError(file, "base", "an existing scene file (" + s.base_file + " not found or not a file)");
    s.base = ParseJsonText(ReadFile(s.base_file), s.base_file);
    if (!s.base.is_object()) throw InputError(s.base_file, "", "a JSON object (a scene)");
  }

  auto check_path = [&](const std::string& path, const json& value, const std::string& key) {
    std::vector<PathToken> tokens;
    if (!SplitPath(path, tokens)) throw InputError(file, key, "a scene path such as lights.sun.irradiance or boxes[0].yaw");
    if (tokens[0].key == "name") throw InputError(file, key, "a scene path other than name (scene names derive from the sweep)");
    json probe = s.base;
    SetJsonPath(probe, path, value, file + " (" + key + ")");
  };

  // Extension: `set` applies the same overrides to every scene (e.g. render.spp).
  if (doc.contains("set")) {
    const ojson& st = doc["set"];
    if (!st.is_object()) throw InputError(file, "set", "an object of scene path -> value applied to every scene");
    for (auto it = st.begin(); it != st.end(); ++it) {
      const json value = json::parse(it.value().dump());
      check_path(it.key(), value, "set." + it.key());
      s.fixed.emplace_back(it.key(), value);
    }
  }

  if (doc.contains("grid")) {
    const ojson& g = doc["grid"];
    if (!g.is_object()) throw InputError(file, "grid", "an object of factor -> list of values");
    for (auto it = g.begin(); it != g.end(); ++it) {
      const std::string key = "grid." + it.key();
      const ojson& values = it.value();
      if (!values.is_array() || values.empty()) throw InputError(file, key, "a non-empty list of values");
      GridFactor f;
      f.name = it.key();
      auto is_named = [](const ojson& v) {
        return v.is_object() && v.size() == 2 && v.contains("name") && v.contains("set");
      };
      f.named_levels = is_named(values[0]);
      std::set<std::string> labels;
      for (size_t i = 0; i < values.size(); ++i) {
        const std::string vkey = key + "[" + std::to_string(i) + "]";
        const ojson& v = values[i];
        GridLevel level;
        if (f.named_levels) {
          if (!is_named(v)) throw InputError(file, vkey, "a named level {\"name\": ..., \"set\": {path: value}} like the factor's first");
          if (!v["name"].is_string() || v["name"].get<std::string>().empty())
            throw InputError(file, vkey + ".name", "a non-empty string");
          if (!v["set"].is_object() || v["set"].empty())
            throw InputError(file, vkey + ".set", "a non-empty object of scene path -> value");
          level.label = v["name"].get<std::string>();
          level.value = level.label;
          for (auto kv = v["set"].begin(); kv != v["set"].end(); ++kv) {
            const json value = json::parse(kv.value().dump());
            check_path(kv.key(), value, vkey + ".set." + kv.key());
            level.set.emplace_back(kv.key(), value);
          }
        } else {
          if (is_named(v)) throw InputError(file, vkey, "a plain value like the factor's first (or make every value a named level)");
          const json value = json::parse(v.dump());
          check_path(f.name, value, key);
          level.value = value;
          level.label = LevelLabel(value);
          level.set.emplace_back(f.name, value);
        }
        if (!labels.insert(level.label).second) throw InputError(file, vkey, "a level distinct from the others");
        f.levels.push_back(std::move(level));
      }
      s.grid.push_back(std::move(f));
      // Checked per factor, so that the product of the level counts never overflows.
      if (s.NumCells() > 10000000) throw InputError(file, "grid", "at most 10 million cells");
    }
  }

  // Paths a grid factor sets (a random draw must not set them too).
  std::set<std::string> grid_paths;
  for (const auto& f : s.grid)
    for (const auto& l : f.levels)
      for (const auto& kv : l.set) grid_paths.insert(kv.first);
  auto parse_ranges = [&](const ojson& obj, const std::string& prefix) {
    std::vector<RandomRange> out;
    if (!obj.is_object()) throw InputError(file, prefix, "an object of scene path -> [lo, hi]");
    for (auto it = obj.begin(); it != obj.end(); ++it) {
      const std::string key = prefix + "." + it.key();
      const ojson& v = it.value();
      if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number() ||
          v[0].get<double>() > v[1].get<double>())
        throw InputError(file, key, "[lo, hi] with lo <= hi");
      RandomRange range;
      range.path = it.key();
      range.lo = v[0].get<double>();
      range.hi = v[1].get<double>();
      range.integer = v[0].is_number_integer() && v[1].is_number_integer();
      // Integer draws count hi - lo + 1 values in a long: bounds exact in a double.
      if (range.integer && (std::abs(range.lo) > 1e15 || std::abs(range.hi) > 1e15))
        throw InputError(file, key, "integer bounds within +-1e15");
      if (!std::isfinite(range.hi - range.lo)) throw InputError(file, key, "[lo, hi] with a finite hi - lo");
      check_path(range.path, range.lo, key);
      if (grid_paths.count(range.path)) throw InputError(file, key, "a path that no grid factor also sets");
      out.push_back(range);
    }
    return out;
  };

  if (doc.contains("random")) {
    if (!doc["random"].is_object()) throw InputError(file, "random", "an object with count and ranges");
    static const std::set<std::string> kRandomKeys = {"count", "ranges", "choices", "require", "like"};
    for (auto it = doc["random"].begin(); it != doc["random"].end(); ++it)
      if (!kRandomKeys.count(it.key()))
        throw InputError(file, "random." + it.key(), "count, ranges, choices, require or like (unknown key)");
    const ojson r = RandomLike(doc["random"], file, base_dir);
    if (r.contains("count")) {
      if (!r["count"].is_number_integer() || r["count"].get<long>() < 0 || r["count"].get<long>() > 100000)
        throw InputError(file, "random.count", "an integer in [0, 100000]");
      s.random_count = r["count"].get<int>();
    }
    if (r.contains("ranges")) s.ranges = parse_ranges(r["ranges"], "random.ranges");
    std::set<std::string> range_paths;
    for (const auto& rr : s.ranges) range_paths.insert(rr.path);
    if (r.contains("choices")) {
      const ojson& c = r["choices"];
      if (!c.is_object()) throw InputError(file, "random.choices", "an object of factor -> list of levels");
      for (auto it = c.begin(); it != c.end(); ++it) {
        const std::string key = "random.choices." + it.key();
        const ojson& values = it.value();
        if (!values.is_array() || values.empty()) throw InputError(file, key, "a non-empty list of levels");
        ChoiceFactor f;
        f.name = it.key();
        for (const auto& g : s.grid)
          if (g.name == f.name) throw InputError(file, key, "a factor name distinct from the grid's");
        std::set<std::string> labels;
        for (size_t i = 0; i < values.size(); ++i) {
          const std::string vkey = key + "[" + std::to_string(i) + "]";
          const ojson& v = values[i];
          ChoiceLevel level;
          if (v.is_object() && v.contains("name")) {
            for (auto kv = v.begin(); kv != v.end(); ++kv)
              if (kv.key() != "name" && kv.key() != "set" && kv.key() != "ranges" && kv.key() != "weight")
                throw InputError(file, vkey + "." + kv.key(), "name, set, ranges or weight (unknown key)");
            if (!v["name"].is_string() || v["name"].get<std::string>().empty())
              throw InputError(file, vkey + ".name", "a non-empty string");
            level.label = v["name"].get<std::string>();
            level.value = level.label;
            if (v.contains("weight")) {
              if (!v["weight"].is_number() || !(v["weight"].get<double>() > 0) ||
                  !std::isfinite(v["weight"].get<double>()))
                throw InputError(file, vkey + ".weight", "a positive number");
              level.weight = v["weight"].get<double>();
            }
            if (v.contains("set")) {
              if (!v["set"].is_object()) throw InputError(file, vkey + ".set", "an object of scene path -> value");
              for (auto kv = v["set"].begin(); kv != v["set"].end(); ++kv) {
                const json value = json::parse(kv.value().dump());
                check_path(kv.key(), value, vkey + ".set." + kv.key());
                if (grid_paths.count(kv.key()) || range_paths.count(kv.key()))
                  throw InputError(file, vkey + ".set." + kv.key(), "a path that no grid factor or range also sets");
                level.set.emplace_back(kv.key(), value);
              }
            }
            if (v.contains("ranges")) {
              level.ranges = parse_ranges(v["ranges"], vkey + ".ranges");
              for (const auto& rr : level.ranges)
                if (range_paths.count(rr.path))
                  throw InputError(file, vkey + ".ranges." + rr.path, "a path that random.ranges does not also draw");
            }
          } else {
            const json value = json::parse(v.dump());
            check_path(f.name, value, vkey);
            if (grid_paths.count(f.name) || range_paths.count(f.name))
              throw InputError(file, key, "a path that no grid factor or range also sets");
            level.value = value;
            level.label = LevelLabel(value);
            level.set.emplace_back(f.name, value);
          }
          if (!labels.insert(level.label).second) throw InputError(file, vkey, "a level distinct from the others");
          f.levels.push_back(std::move(level));
        }
        s.choices.push_back(std::move(f));
      }
    }
    if (r.contains("require")) {
      const ojson& q = r["require"];
      if (!q.is_object()) throw InputError(file, "random.require", "an object (boxes_in_view, max_disparity_frac, max_attempts)");
      for (auto it = q.begin(); it != q.end(); ++it) {
        const std::string key = "random.require." + it.key();
        const ojson& v = it.value();
        if (it.key() == "boxes_in_view") {
          if (!v.is_number() || v.get<double>() < 0 || v.get<double>() > 1000)
            throw InputError(file, key, "a margin in pixels in [0, 1000]");
          s.require.boxes_in_view_px = v.get<double>();
        } else if (it.key() == "max_disparity_frac") {
          if (!v.is_number() || !(v.get<double>() > 0) || v.get<double>() > 1)
            throw InputError(file, key, "a fraction of the image width in (0, 1]");
          s.require.max_disparity_frac = v.get<double>();
        } else if (it.key() == "max_attempts") {
          if (!v.is_number_integer() || v.get<long>() < 1 || v.get<long>() > 100000)
            throw InputError(file, key, "an integer in [1, 100000]");
          s.require.max_attempts = v.get<int>();
        } else {
          throw InputError(file, key, "boxes_in_view, max_disparity_frac or max_attempts (unknown key)");
        }
      }
    }
    if (s.random_count > 0 && s.ranges.empty() && s.choices.empty())
      throw InputError(file, "random.ranges", "at least one range or choice when count > 0");
  }
  if (doc.contains("split")) {
    const ojson& sp = doc["split"];
    if (!sp.is_object() || sp.size() != 1 || !sp.contains("tune") || !sp["tune"].is_number() ||
        !(sp["tune"].get<double>() > 0) || !(sp["tune"].get<double>() < 1))
      throw InputError(file, "split", "{\"tune\": F} with F in (0, 1), the fraction of scenes for tuning");
    s.tune_fraction = sp["tune"].get<double>();
    for (const auto& f : s.grid)
      if (f.name == "split") throw InputError(file, "grid.split", "a factor name other than split (split is set)");
  }
  if (static_cast<long>(s.NumCells()) * s.DrawsPerCell() > 10000000)
    throw InputError(file, "random.count", "at most 10 million scenes in all");
  return s;
}

namespace {

// Uniform in [0, 1) from a key string.
double UniformOf(const std::string& key) {
  return static_cast<double>(SplitMix64(HashString(key)) >> 11) * (1.0 / 9007199254740992.0);
}

json DrawRange(const RandomRange& r, double u) {
  if (r.integer) {
    const long lo = static_cast<long>(r.lo), hi = static_cast<long>(r.hi);
    return std::min(hi, lo + static_cast<long>(std::floor(u * double(hi - lo + 1))));
  }
  return r.lo + u * (r.hi - r.lo);
}

// random.require on a drawn scene: the geometry only (materials stripped, so that image
// textures are not loaded for every attempt).
bool MeetsRequire(const Sweep& sweep, const json& scene_json, const std::string& where) {
  const SweepRequire& q = sweep.require;
  json geo = scene_json;
  if (geo.contains("floor") && geo["floor"].is_object()) geo["floor"].erase("material");
  if (geo.contains("boxes") && geo["boxes"].is_array())
    for (auto& b : geo["boxes"])
      if (b.is_object()) b.erase("material");
  const render::Scene scene = render::ParseScene(geo, where, ".");
  const render::CameraSpec& c = scene.camera;
  const Pose eyes[2] = {c.LeftPose(), c.RightPose()};
  for (const auto& b : scene.boxes) {
    for (const Eigen::Vector3d& corner : b.AsBox().Corners()) {
      for (int e = 0; e < 2; ++e) {
        const Eigen::Vector3d x = eyes[e].ToCamera(corner);
        if (!(x.z() > 1e-3)) return false;
        const double u = c.fx * x.x() / x.z() + c.cx, v = c.fy * x.y() / x.z() + c.cy;
        if (q.boxes_in_view_px >= 0) {
          const double m = q.boxes_in_view_px;
          if (u < m || v < m || u > c.width - 1 - m || v > c.height - 1 - m) return false;
        }
        if (e == 0 && q.max_disparity_frac > 0 && c.fx * c.baseline / x.z() > q.max_disparity_frac * c.width)
          return false;
      }
    }
  }
  return true;
}

}  // namespace

std::string SplitOf(uint64_t seed, double tune_fraction) {
  const double u = static_cast<double>(SplitMix64(seed ^ 0x5b1175ULL) >> 11) * (1.0 / 9007199254740992.0);
  return u < tune_fraction ? "tune" : "test";
}

std::vector<std::string> Sweep::FactorNames() const {
  std::vector<std::string> names;
  for (const auto& f : grid) names.push_back(f.name);
  for (const auto& c : choices) names.push_back(c.name);
  for (const auto& r : ranges) names.push_back(r.path);
  std::set<std::string> seen(names.begin(), names.end());
  for (const auto& c : choices)
    for (const auto& l : c.levels)
      for (const auto& r : l.ranges)
        if (seen.insert(r.path).second) names.push_back(r.path);
  if (tune_fraction >= 0) names.push_back("split");
  return names;
}

SweepItem ExpandItem(const Sweep& sweep, int index) {
  STEPOVER_CHECK(index >= 0 && index < sweep.NumScenes());
  SweepItem base;
  base.index = index;
  base.cell = index / sweep.DrawsPerCell();
  base.draw = sweep.random_count > 0 ? index % sweep.DrawsPerCell() : -1;
  base.name = sweep.name + "_" + ZeroPad(base.cell, Digits(std::max(0, sweep.NumCells() - 1)));
  if (base.draw >= 0) base.name += "_r" + ZeroPad(base.draw, Digits(sweep.random_count - 1));
  base.scene_json = sweep.base;
  base.scene_json["name"] = base.name;
  base.scene_json["seed"] = SceneSeed(sweep.name, base.cell, base.draw);
  // Cell -> level per factor, the last factor fastest (row-major).
  for (const auto& kv : sweep.fixed) SetJsonPath(base.scene_json, kv.first, kv.second, sweep.file);
  int rest = base.cell;
  std::vector<int> level(sweep.grid.size());
  for (int f = static_cast<int>(sweep.grid.size()) - 1; f >= 0; --f) {
    const int n = static_cast<int>(sweep.grid[f].levels.size());
    level[f] = rest % n;
    rest /= n;
  }
  const std::string where = sweep.file + " (scene " + base.name + ")";
  for (size_t f = 0; f < sweep.grid.size(); ++f) {
    const GridLevel& l = sweep.grid[f].levels[level[f]];
    base.factors.emplace_back(sweep.grid[f].name, l.value);
    for (const auto& kv : l.set) {
      SetJsonPath(base.scene_json, kv.first, kv.second, where);
      base.keys.push_back(kv);
    }
  }
  const bool constrained = sweep.require.Any() && (!sweep.ranges.empty() || !sweep.choices.empty());
  const int attempts = constrained ? sweep.require.max_attempts : 1;
  for (int attempt = 0; attempt < attempts; ++attempt) {
    SweepItem item = base;
    item.attempt = attempt;
    // Attempt 0 keys the draws as a sweep without `require` does.
    const std::string key = sweep.name + "|random|" + std::to_string(item.cell) + "|" + std::to_string(item.draw) +
                            (attempt > 0 ? "|a" + std::to_string(attempt) : std::string()) + "|";
    auto apply = [&](const std::string& path, const json& value) {
      SetJsonPath(item.scene_json, path, value, where);
      item.keys.emplace_back(path, value);
    };
    std::vector<const ChoiceLevel*> picked;
    for (const auto& c : sweep.choices) {
      double total = 0;
      for (const auto& l : c.levels) total += l.weight;
      double u = UniformOf(key + "choice|" + c.name) * total;
      const ChoiceLevel* chosen = &c.levels.back();
      for (const auto& l : c.levels) {
        if (u < l.weight) {
          chosen = &l;
          break;
        }
        u -= l.weight;
      }
      picked.push_back(chosen);
      item.factors.emplace_back(c.name, chosen->value);
      for (const auto& kv : chosen->set) apply(kv.first, kv.second);
    }
    for (const auto& r : sweep.ranges) {
      const json value = DrawRange(r, UniformOf(key + r.path));
      apply(r.path, value);
      item.factors.emplace_back(r.path, value);
    }
    for (const ChoiceLevel* l : picked)
      for (const auto& r : l->ranges) {
        const json value = DrawRange(r, UniformOf(key + r.path));
        apply(r.path, value);
        item.factors.emplace_back(r.path, value);
      }
    const json& seed = item.scene_json["seed"];
    item.seed = seed.is_number_unsigned() || seed.is_number_integer() ? seed.get<uint64_t>() : 0;
    if (sweep.tune_fraction >= 0) item.factors.emplace_back("split", SplitOf(item.seed, sweep.tune_fraction));
    if (!constrained || MeetsRequire(sweep, item.scene_json, where)) return item;
  }
  throw InputError(sweep.file, "random.require",
                   "constraints that some draw meets (none of " + std::to_string(attempts) + " attempts for scene " +
                       base.name + " did)");
}

std::vector<SweepItem> ExpandSweep(const Sweep& sweep) {
  std::vector<SweepItem> items;
  items.reserve(sweep.NumScenes());
  for (int i = 0; i < sweep.NumScenes(); ++i) items.push_back(ExpandItem(sweep, i));
  return items;
}

std::vector<int> ShardIndices(int num_scenes, int shard, int num_shards) {
  STEPOVER_CHECK(num_shards >= 1 && shard >= 0 && shard < num_shards);
  std::vector<int> out;
  for (int i = shard; i < num_scenes; i += num_shards) out.push_back(i);
  return out;
}

render::Scene BuildScene(const Sweep& sweep, const SweepItem& item) {
  const std::string base_dir = fs::path(sweep.base_file).parent_path().string();
  return render::ParseScene(item.scene_json, sweep.file + " (scene " + item.name + ", base " + sweep.base_file + ")",
                            base_dir);
}

Shard ResolveShard(const std::string& flag, int num_shards_flag) {
  auto parse_int = [](const char* s, long& v) {
    if (!s || !*s) return false;
    char* end = nullptr;
    v = std::strtol(s, &end, 10);
    return *end == '\0';
  };
  Shard shard;
  if (!flag.empty()) {
    const size_t slash = flag.find('/');
    long k = -1, n = -1;
    if (slash == std::string::npos || !parse_int(flag.substr(0, slash).c_str(), k) ||
        !parse_int(flag.substr(slash + 1).c_str(), n) || n < 1 || k < 0 || k >= n)
      throw InputError("--shard", "", "K/N with 0 <= K < N (got '" + flag + "')");
    shard.index = static_cast<int>(k), shard.count = static_cast<int>(n), shard.source = "--shard";
    return shard;
  }
  const char* slurm_id = std::getenv("SLURM_ARRAY_TASK_ID");
  const char* slurm_count = std::getenv("SLURM_ARRAY_TASK_COUNT");
  if (slurm_id && slurm_count) {
    long id, count, min = 0;
    if (!parse_int(slurm_id, id) || !parse_int(slurm_count, count) || count < 1)
      throw InputError("SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT", "", "integers");
    const char* slurm_min = std::getenv("SLURM_ARRAY_TASK_MIN");
    if (slurm_min && !parse_int(slurm_min, min)) throw InputError("SLURM_ARRAY_TASK_MIN", "", "an integer");
    if (id - min < 0 || id - min >= count)
      throw InputError("SLURM_ARRAY_TASK_ID", "", "a contiguous array (--array=0-" + std::to_string(count - 1) + ")");
    shard.index = static_cast<int>(id - min), shard.count = static_cast<int>(count), shard.source = "slurm";
    return shard;
  }
  const char* k8s = std::getenv("JOB_COMPLETION_INDEX");
  if (k8s) {
    long id;
    if (!parse_int(k8s, id) || id < 0) throw InputError("JOB_COMPLETION_INDEX", "", "a non-negative integer");
    if (num_shards_flag < 1)
      throw InputError("--shards", "", "the number of shards (the job's completions), since JOB_COMPLETION_INDEX is set");
    if (id >= num_shards_flag) throw InputError("JOB_COMPLETION_INDEX", "", "an index below --shards");
    shard.index = static_cast<int>(id), shard.count = num_shards_flag, shard.source = "kubernetes";
    return shard;
  }
  if (num_shards_flag > 1)
    throw InputError("--shards", "", "--shard K/N, or JOB_COMPLETION_INDEX set (Kubernetes indexed job)");
  shard.source = "default";
  return shard;
}

}  // namespace stepover::eval
