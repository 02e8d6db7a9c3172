#include "eval/dataset.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>

#include <oneapi/tbb/parallel_for.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/calib.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/json.h"
#include "core/progress.h"
#include "eval/sha256.h"
#include "pipeline/stereo_input.h"

namespace stepover::eval {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

std::string KittiName(int index) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06d_10.png", index);
  return buf;
}

// Parses "<hex>  <path>" lines; false when malformed.
bool ReadChecksums(const std::string& path, std::vector<std::pair<std::string, std::string>>& out) {
  out.clear();
  std::ifstream in(path);
  if (!in) return false;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    if (line.size() < 67 || line[64] != ' ' || line[65] != ' ') return false;
    out.emplace_back(line.substr(66), line.substr(0, 64));  // path, hash
  }
  return !out.empty();
}

// Removes the temporaries an interrupted writer may have left (".<stem>.tmp<pid>_<n><ext>"),
// of files whose name starts with `stem` (every file when empty). Called under the
// scene's lock, so that no live writer's temporary goes.
void RemoveStaleTemporaries(const fs::path& dir, const std::string& stem = "") {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.size() > 1 && n[0] == '.' && n.find(".tmp") != std::string::npos && n.compare(1, stem.size(), stem) == 0)
      fs::remove(e.path(), ec);
  }
}

// An exclusive flock on `path` (created), held until destruction. Where the file cannot
// be created because the folder is read-only (nobody can write there either) or the file
// system has no locks, it holds none.
class FileLock {
 public:
  explicit FileLock(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) {
      if (errno == EROFS || errno == EACCES || errno == EPERM) return;
      throw std::runtime_error("cannot open " + path + ": " + std::strerror(errno));
    }
    while (::flock(fd_, LOCK_EX) != 0) {
      if (errno == EINTR) continue;
      if (errno == ENOLCK || errno == EOPNOTSUPP || errno == EINVAL) break;
      const int err = errno;
      ::close(fd_);
      throw std::runtime_error("cannot lock " + path + ": " + std::strerror(err));
    }
  }
  ~FileLock() {
    if (fd_ >= 0) ::close(fd_);  // closing releases the lock
  }
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_ = -1;
};

// Serialises the manifest writers of a dataset folder across processes (the shards of
// an array job, on any node that shares the folder): each scans the scene folders and
// writes under the lock, so the last writer sees every scene any shard finished before
// it. Without it, a shard could scan, another finish and write, and the first then
// rename its older, incomplete manifest over the full one. Where the file system has
// no locks (flock fails), the manifest is written unlocked, as a rerun would fix it.
class ManifestLock {
 public:
  explicit ManifestLock(const fs::path& dataset_dir) : lock_((dataset_dir / ".manifest.lock").string()) {}

 private:
  FileLock lock_;
};

}  // namespace

struct SceneLock::Impl {
  explicit Impl(const std::string& path) : lock(path) {}
  FileLock lock;
};

SceneLock::SceneLock(const std::string& dataset_dir, const std::string& name) {
  const fs::path dir = fs::path(dataset_dir) / ".locks";
  std::error_code ec;
  fs::create_directories(dir, ec);  // a read-only dataset: FileLock holds none
  impl_ = std::make_unique<Impl>((dir / (name + ".lock")).string());
}

SceneLock::~SceneLock() = default;

void DatasetOptions::Check() const {
  if (out_dir.empty()) throw InputError("--out", "", "a dataset folder");
  STEPOVER_CHECK_GE(shard.count, 1);
  STEPOVER_CHECK_GE(shard.index, 0);
  STEPOVER_CHECK_LT(shard.index, shard.count);
}

const std::vector<std::string>& PairFiles() {
  static const std::vector<std::string> kFiles = {
      "left.png",       "right.png",      "calib.yml",     "calib.txt",      "depth_left.exr",     "depth_right.exr",
      "disp0.pfm",      "disp1.pfm",      "mask_left.png", "mask_right.png", "occlusion_left.png", "robot.json",
      "truth.json"};
  return kFiles;
}

std::vector<std::string> KittiFiles(int index) {
  const std::string n = KittiName(index);
  return {"kitti/image_2/" + n, "kitti/image_3/" + n, "kitti/disp_occ_0/" + n, "kitti/disp_noc_0/" + n};
}

cv::Mat KittiDisparity(const cv::Mat& disp) {
  STEPOVER_CHECK(disp.type() == CV_32FC1);
  cv::Mat out(disp.size(), CV_16UC1, cv::Scalar(0));
  for (int y = 0; y < disp.rows; ++y) {
    const float* d = disp.ptr<float>(y);
    uint16_t* o = out.ptr<uint16_t>(y);
    for (int x = 0; x < disp.cols; ++x) {
      if (!std::isfinite(d[x]) || d[x] <= 0) continue;
      // KITTI devkit: d = png / 256, 0 = invalid; the smallest valid value is 1.
      const double v = std::round(double(d[x]) * 256.0);
      o[x] = static_cast<uint16_t>(std::min(65535.0, std::max(1.0, v)));
    }
  }
  return out;
}

cv::Mat KittiDisparityToFloat(const cv::Mat& png16) {
  STEPOVER_CHECK(png16.type() == CV_16UC1);
  cv::Mat out(png16.size(), CV_32FC1);
  for (int y = 0; y < png16.rows; ++y) {
    const uint16_t* p = png16.ptr<uint16_t>(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < png16.cols; ++x)
      o[x] = p[x] == 0 ? std::numeric_limits<float>::infinity() : static_cast<float>(p[x] / 256.0);
  }
  return out;
}

bool SceneComplete(const std::string& dataset_dir, const std::string& name, int index, bool kitti) {
  const fs::path dir = fs::path(dataset_dir) / name;
  std::error_code ec;
  if (!fs::exists(dir / "truth.json", ec)) return false;
  std::vector<std::pair<std::string, std::string>> sums;
  if (!ReadChecksums((dir / kChecksumFile).string(), sums)) return false;
  std::map<std::string, std::string> listed(sums.begin(), sums.end());
  std::vector<std::string> expected = PairFiles();
  if (kitti)
    for (const auto& k : KittiFiles(index)) expected.push_back("../" + k);
  for (const auto& f : expected)
    if (!listed.count(f)) return false;
  for (const auto& [file, hash] : listed) {
    const fs::path p = dir / file;
    if (!fs::is_regular_file(p, ec)) return false;
    if (Sha256File(p.string()) != hash) return false;
  }
  return true;
}

void WriteScene(const std::string& dataset_dir, const SweepItem& item, const render::StereoPair& pair, bool kitti) {
  const fs::path dir = fs::path(dataset_dir) / item.name;
  MakeDirs(dir.string());
  std::error_code ec;
  fs::remove(dir / kChecksumFile, ec);  // no longer complete until the new list is written
  RemoveStaleTemporaries(dir);
  if (kitti)
    for (const char* sub : {"image_2", "image_3", "disp_occ_0", "disp_noc_0"})
      RemoveStaleTemporaries(fs::path(dataset_dir) / "kitti" / sub, fs::path(KittiName(item.index)).stem().string());
  render::WriteStereoPair(dir.string(), pair);  // truth.json last
  std::vector<std::string> files = PairFiles();
  if (kitti) {
    const std::string n = KittiName(item.index);
    const fs::path k = fs::path(dataset_dir) / "kitti";
    for (const char* sub : {"image_2", "image_3", "disp_occ_0", "disp_noc_0"}) MakeDirs((k / sub).string());
    WriteImageAtomic((k / "image_2" / n).string(), pipeline::ToBgr8(pair.left));
    WriteImageAtomic((k / "image_3" / n).string(), pipeline::ToBgr8(pair.right));
    WriteImageAtomic((k / "disp_occ_0" / n).string(), KittiDisparity(pair.disp0));
    cv::Mat noc = pair.disp0.clone();
    if (!pair.occlusion_left.empty())
      noc.setTo(std::numeric_limits<float>::infinity(), pair.occlusion_left != 0);
    WriteImageAtomic((k / "disp_noc_0" / n).string(), KittiDisparity(noc));
    for (const auto& f : KittiFiles(item.index)) files.push_back("../" + f);
  }
  std::ostringstream sums;
  for (const auto& f : files) sums << Sha256File((dir / f).string()) << "  " << f << "\n";
  WriteFileAtomic((dir / kChecksumFile).string(), sums.str());
}

std::vector<std::string> WriteManifest(const std::string& dataset_dir, const Sweep& sweep, bool kitti) {
  MakeDirs(dataset_dir);
  const ManifestLock lock(dataset_dir);
  json m;
  m["sweep"] = sweep.name;
  m["sweep_file"] = sweep.file;
  m["base"] = sweep.base_file;
  m["num_scenes"] = sweep.NumScenes();
  m["layouts"] = kitti ? json::array({"middlebury", "kitti"}) : json::array({"middlebury"});
  m["checksum_file"] = kChecksumFile;
  json scenes = json::array(), missing = json::array();
  std::ostringstream kitti_index;
  for (int i = 0; i < sweep.NumScenes(); ++i) {
    const SweepItem item = ExpandItem(sweep, i);
    if (kitti) kitti_index << KittiName(i) << " " << item.name << "\n";
    std::vector<std::pair<std::string, std::string>> sums;
    const fs::path dir = fs::path(dataset_dir) / item.name;
    std::error_code ec;
    // Complete: a checksum list, and every file it lists still there (a scene whose file
    // vanished since it was written is missing, not listed with a hash of nothing).
    bool complete = fs::exists(dir / "truth.json", ec) && ReadChecksums((dir / kChecksumFile).string(), sums);
    for (size_t f = 0; complete && f < sums.size(); ++f) complete = fs::is_regular_file(dir / sums[f].first, ec);
    if (!complete) {
      missing.push_back(item.name);
      continue;
    }
    json s;
    s["name"] = item.name;
    s["index"] = item.index;
    s["cell"] = item.cell;
    if (item.draw >= 0) s["draw"] = item.draw;
    s["seed"] = item.seed;
    json factors = json::object();
    for (const auto& [k, v] : item.factors) factors[k] = v;
    s["factors"] = factors;
    json files = json::object();
    for (const auto& [file, hash] : sums) {
      const std::string rel = file.rfind("../", 0) == 0 ? file.substr(3) : item.name + "/" + file;
      files[rel] = hash;
    }
    s["sha256"] = files;
    scenes.push_back(s);
  }
  m["complete"] = scenes.size();
  m["scenes"] = scenes;
  m["missing"] = missing;
  WriteFileAtomic((fs::path(dataset_dir) / "manifest.json").string(), m.dump(1) + "\n");
  if (kitti) WriteFileAtomic((fs::path(dataset_dir) / "kitti" / "index.txt").string(), kitti_index.str());
  return missing.get<std::vector<std::string>>();
}

DatasetResult GenerateDataset(const Sweep& sweep, const DatasetOptions& options) {
  options.Check();
  const auto t0 = std::chrono::steady_clock::now();
  DatasetResult result;
  result.scenes_total = sweep.NumScenes();
  const std::vector<int> indices = ShardIndices(sweep.NumScenes(), options.shard.index, options.shard.count);
  result.scenes_shard = static_cast<int>(indices.size());
  CheckWritableDir(options.out_dir);  // a read-only folder fails now, not after the first render

  // Validate every scene of the shard before any work: a bad override is exit 2 now.
  std::vector<SweepItem> items;
  items.reserve(indices.size());
  for (int i : indices) {
    items.push_back(ExpandItem(sweep, i));
    BuildScene(sweep, items.back());
  }

  std::mutex mu;
  Progress progress("dataset " + sweep.name + " shard " + std::to_string(options.shard.index) + "/" +
                        std::to_string(options.shard.count),
                    static_cast<long>(items.size()), "pairs");
  tbb::parallel_for(size_t(0), items.size(), size_t(1), [&](size_t k) {
    const SweepItem& item = items[k];
    const fs::path dir = fs::path(options.out_dir) / item.name;
    // Another process on this folder (a second run, a shard given the same index, eval
    // --dataset) renders this scene now: wait for it, then find the scene complete.
    const SceneLock lock(options.out_dir, item.name);
    std::error_code ec;
    const bool existed = fs::exists(dir, ec);
    if (existed && SceneComplete(options.out_dir, item.name, item.index, options.kitti)) {
      std::lock_guard<std::mutex> lock(mu);
      ++result.skipped;
    } else {
      const render::Scene scene = BuildScene(sweep, item);
      render::RenderOptions ro;
      ro.progress = false;
      const auto tr = std::chrono::steady_clock::now();
      const render::StereoPair pair = render::RenderStereoPair(scene, ro);
      const double ms = MsSince(tr);
      WriteScene(options.out_dir, item, pair, options.kitti);
      std::lock_guard<std::mutex> lock(mu);
      ++result.rendered;
      if (existed) ++result.redone;
      result.render_ms += ms;
      result.rendered_names.push_back(item.name);
    }
    if (options.progress) progress.Add();
  });
  progress.Finish();
  std::sort(result.rendered_names.begin(), result.rendered_names.end());
  const std::vector<std::string> missing = WriteManifest(options.out_dir, sweep, options.kitti);
  // A scene of this shard that is not complete now lost a file during the run (deleted,
  // or its folder replaced): an error, and the next run renders it again.
  for (const SweepItem& item : items)
    if (std::find(missing.begin(), missing.end(), item.name) != missing.end())
      throw std::runtime_error((fs::path(options.out_dir) / item.name).string() +
                               ": incomplete at the end of the run (a file vanished during it); run again to render it");
  result.wall_ms = MsSince(t0);
  return result;
}

bool LoadOrAddScene(const std::string& dataset_dir, const SweepItem& item, bool kitti,
                    const std::function<render::StereoPair()>& render, render::StereoPair* pair) {
  const SceneLock lock(dataset_dir, item.name);
  if (SceneComplete(dataset_dir, item.name, item.index, false)) {
    const std::string dir = (fs::path(dataset_dir) / item.name).string();
    try {
      *pair = LoadPairFolder(dir);
      return true;
    } catch (const InputError& e) {
      std::fprintf(stderr, "stepover: %s: rendered again (read back failed: %s)\n", dir.c_str(), e.what());
    }
  }
  *pair = render();
  WriteScene(dataset_dir, item, *pair, kitti);
  return false;
}

render::StereoPair LoadPairFolder(const std::string& dir_str) {
  const fs::path dir(dir_str);
  render::StereoPair pair;
  pair.left = ReadImage((dir / "left.png").string());
  pair.right = ReadImage((dir / "right.png").string());
  pair.calib = ReadCalibYml((dir / "calib.yml").string());
  pair.mask_left = ReadImage((dir / "mask_left.png").string());
  std::error_code ec;
  if (fs::exists(dir / "occlusion_left.png", ec)) pair.occlusion_left = ReadImage((dir / "occlusion_left.png").string());
  pair.disp0 = ReadPfm((dir / "disp0.pfm").string());
  pair.depth_left = ReadExrDepth((dir / "depth_left.exr").string());
  const std::string truth = (dir / "truth.json").string();
  pair.truth = ParseJsonText(ReadFile(truth), truth);
  // The true rig: calib.yml's unless a `prior` perturbed it (truth.json's calib_truth).
  pair.calib_true = pair.calib;
  if (pair.truth.contains("calib_truth")) {
    const auto& ct = pair.truth["calib_truth"];
    try {
      const double fx = ct.at("fx"), fy = ct.at("fy"), b = ct.at("baseline");
      pair.calib_true = MakeParallelRig(pair.calib.image_width, pair.calib.image_height, fx, fy, pair.calib.cx(),
                                        pair.calib.cy(), b);
      pair.calib_true.camera_height = ct.at("camera_height").get<double>();
      const auto& fp = ct.at("floor_plane_left");
      pair.calib_true.floor_plane = cv::Vec4d(fp.at(0), fp.at(1), fp.at(2), fp.at(3));
    } catch (const nlohmann::json::exception&) {
      throw InputError(truth, "calib_truth", "camera_height, floor_plane_left [4], fx, fy, baseline (numbers)");
    }
  }
  if (pair.mask_left.type() != CV_16UC1) throw InputError((dir / "mask_left.png").string(), "", "a 16-bit single-channel mask");
  if (!pair.occlusion_left.empty() &&
      (pair.occlusion_left.type() != CV_8UC1 || pair.occlusion_left.size() != pair.mask_left.size()))
    throw InputError((dir / "occlusion_left.png").string(), "", "an 8-bit single-channel mask of mask_left.png's size");
  return pair;
}

}  // namespace stepover::eval
