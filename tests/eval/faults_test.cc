// Injected faults on `stepover render`, `dataset` and `eval --dataset` (issue 14): the
// output disk fills up (a small tmpfs), the output folder is read-only (a tmpfs
// remounted read-only: root ignores file modes), a file vanishes in the middle of a
// dataset, two processes work on one dataset folder. Each must end with a clear error
// (exit 2, one line naming the file and what went wrong) or succeed, never crash; leave
// no temporary and no partial file (every file present is byte for byte the one an
// undisturbed run writes); and the next run must complete and verify.
//
// Mounting needs root (CI runs the tests as root); where it is impossible the tests say
// so and fail. Tiny scenes (160x120, spp 1) keep each test to seconds.
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "eval/dataset.h"
#include "eval/sha256.h"
#include "tests/run_stepover.h"

namespace stepover::eval {
namespace {
namespace faults_test {
namespace fs = std::filesystem;
using test_util::RunStepover;
using test_util::Stderr;

std::string TmpDir(const std::string& name) {
  const char* t = std::getenv("STEPOVER_TEST_TMP");
  const fs::path p = fs::path(t ? t : "/tmp") / ("faults_test_" + name);
  ::umount2(p.string().c_str(), MNT_DETACH);  // a mount left by a crashed run
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

// A tmpfs mounted on `dir` for the life of the object.
class Tmpfs {
 public:
  Tmpfs(const std::string& dir, const std::string& options) : dir_(dir) {
    fs::create_directories(dir);
    if (::mount("tmpfs", dir.c_str(), "tmpfs", 0, options.c_str()) != 0)
      error_ = "cannot mount a tmpfs (" + options + ") on " + dir + ": " + std::strerror(errno) +
               " (these fault tests need root and mount(2))";
  }
  ~Tmpfs() {
    if (error_.empty()) ::umount2(dir_.c_str(), MNT_DETACH);
  }
  const std::string& error() const { return error_; }
  // New options (size=..., ro, rw) on the mounted tmpfs; its files stay.
  bool Remount(const std::string& options, bool read_only) {
    const unsigned long flags = MS_REMOUNT | (read_only ? MS_RDONLY : 0);
    return ::mount("tmpfs", dir_.c_str(), "tmpfs", flags, options.c_str()) == 0;
  }

 private:
  std::string dir_, error_;
};

#define ASSERT_MOUNTED(t) ASSERT_TRUE((t).error().empty()) << (t).error()

// The scene and sweep files of the tests: paper_box's rig at 160x120, spp 1.
nlohmann::json TinyScene() {
  nlohmann::json s = nlohmann::json::parse(ReadFile(std::string(STEPOVER_SOURCE_DIR) + "/scenes/paper_box.json"));
  s.erase("description");
  s["camera"]["width"] = 160, s["camera"]["height"] = 120;
  s["camera"]["fx"] = 150.0, s["camera"]["fy"] = 150.0;
  s["camera"]["cx"] = 79.5, s["camera"]["cy"] = 59.5;
  s["render"]["spp"] = 1;
  return s;
}

// A sweep of `n` tiny scenes (box yaw 0, 10, ...), in `dir` (with its base scene).
std::string TinySweep(const std::string& dir, int n) {
  WriteFileAtomic(dir + "/tiny_base.json", TinyScene().dump(1));
  nlohmann::json yaw = nlohmann::json::array();
  for (int i = 0; i < n; ++i) yaw.push_back(10.0 * i);
  WriteFileAtomic(dir + "/tiny.json",
                  nlohmann::json{{"name", "tiny"}, {"base", "tiny_base.json"}, {"grid", {{"boxes[0].yaw", yaw}}}}.dump());
  return dir + "/tiny.json";
}

struct Result {
  int rc = -1;
  std::string out;  // stdout and stderr
  // The lines that start with "stepover:" (the error channel).
  std::vector<std::string> Errors() const {
    std::vector<std::string> lines;
    size_t i = 0;
    while (i < out.size()) {
      size_t j = out.find('\n', i);
      if (j == std::string::npos) j = out.size();
      if (out.compare(i, 9, "stepover:") == 0) lines.push_back(out.substr(i, j - i));
      i = j + 1;
    }
    return lines;
  }
};

Result Stepover(const std::string& args) {
  Result r;
  r.out = RunStepover(args, &r.rc, Stderr::kCapture);
  return r;
}

// Exit 2 with exactly one error line, naming `file_prefix` and `reason`.
void ExpectCleanError(const Result& r, const std::string& file_prefix, const std::string& reason) {
  EXPECT_EQ(r.rc, 2) << r.out;
  const std::vector<std::string> errors = r.Errors();
  ASSERT_EQ(errors.size(), 1u) << r.out;
  EXPECT_NE(errors[0].find(file_prefix), std::string::npos) << errors[0];
  EXPECT_NE(errors[0].find(reason), std::string::npos) << errors[0];
}

// Every regular file under `dir` (relative path -> bytes), the lock files aside.
std::map<std::string, std::string> Files(const fs::path& dir) {
  std::map<std::string, std::string> files;
  if (!fs::exists(dir)) return files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string rel = fs::relative(e.path(), dir).string();
    if (e.is_regular_file() && rel.rfind(".locks/", 0) != 0 && rel != ".manifest.lock") files[rel] = ReadFile(e.path().string());
  }
  return files;
}

// No temporary anywhere under `dir`, and every file there is the reference's, byte for
// byte (manifest.json aside when `manifest` is false: it lists what was complete).
void ExpectOnlyCompleteFiles(const fs::path& dir, const fs::path& reference, bool manifest = true) {
  const auto want = Files(reference);
  for (const auto& [rel, bytes] : Files(dir)) {
    EXPECT_EQ(fs::path(rel).filename().string().find(".tmp"), std::string::npos) << "temporary left: " << rel;
    if (!manifest && rel == "manifest.json") continue;
    const auto it = want.find(rel);
    if (it == want.end()) {
      ADD_FAILURE() << "unexpected file " << rel;
    } else {
      EXPECT_TRUE(it->second == bytes) << rel << " differs from an undisturbed run's (partial or corrupt)";
    }
  }
}

void ExpectSameFiles(const fs::path& dir, const fs::path& reference) {
  ExpectOnlyCompleteFiles(dir, reference);
  const auto got = Files(dir);
  for (const auto& [rel, bytes] : Files(reference)) EXPECT_TRUE(got.count(rel)) << "missing " << rel;
}

std::string Scene(const std::string& dir, const std::string& name) {
  WriteFileAtomic(dir + "/" + name + ".json", TinyScene().dump(1));
  return dir + "/" + name + ".json";
}

uintmax_t TotalSize(const fs::path& dir) {
  uintmax_t n = 0;
  for (const auto& [rel, bytes] : Files(dir)) n += bytes.size();
  return n;
}

// The tmpfs size (bytes, whole pages) that holds about `fraction` of `bytes`.
std::string SizeFor(uintmax_t bytes, double fraction) {
  return "size=" + std::to_string((static_cast<uintmax_t>(bytes * fraction) / 4096 + 1) * 4096);
}

TEST(DiskFull, RenderFailsCleanlyAndTheNextRunCompletes) {
  const std::string dir = TmpDir("render_full");
  const std::string scene = Scene(dir, "scene");
  ASSERT_EQ(Stepover("render " + scene + " --out " + dir + "/ref --quiet").rc, 0);
  Tmpfs disk(dir + "/disk", SizeFor(TotalSize(dir + "/ref"), 0.5));
  ASSERT_MOUNTED(disk);
  const std::string out = dir + "/disk/pair";
  ExpectCleanError(Stepover("render " + scene + " --out " + out + " --quiet"), out + "/", "No space left on device");
  EXPECT_FALSE(fs::exists(out + "/truth.json"));  // the folder is marked incomplete
  ExpectOnlyCompleteFiles(out, dir + "/ref");
  // Space again: the same command completes, every file the reference's.
  ASSERT_TRUE(disk.Remount("size=8m", false));
  EXPECT_EQ(Stepover("render " + scene + " --out " + out + " --quiet").rc, 0);
  ExpectSameFiles(out, dir + "/ref");
}

TEST(DiskFull, DatasetFailsCleanlyAndTheNextRunVerifies) {
  const std::string dir = TmpDir("dataset_full");
  const std::string sweep = TinySweep(dir, 3);
  ASSERT_EQ(Stepover("dataset " + sweep + " --out " + dir + "/ref --quiet --threads 1").rc, 0);
  const uintmax_t total = TotalSize(dir + "/ref");

  // stepover dataset: the disk fills in the second scene.
  Tmpfs disk(dir + "/disk", SizeFor(total, 0.5));
  ASSERT_MOUNTED(disk);
  const std::string ds = dir + "/disk/ds";
  ExpectCleanError(Stepover("dataset " + sweep + " --out " + ds + " --quiet --threads 1"), ds + "/",
                   "No space left on device");
  ExpectOnlyCompleteFiles(ds, dir + "/ref");
  for (int i = 0; i < 3; ++i) {  // a scene with its checksum list verifies; the others have none
    const std::string name = "tiny_" + std::to_string(i);
    if (fs::exists(ds + "/" + name + "/" + kChecksumFile)) {
      EXPECT_TRUE(SceneComplete(ds, name, i, false)) << name;
    }
  }
  ASSERT_TRUE(disk.Remount("size=8m", false));
  EXPECT_EQ(Stepover("dataset " + sweep + " --out " + ds + " --quiet --threads 1").rc, 0);
  ExpectSameFiles(ds, dir + "/ref");
}

TEST(DiskFullEval, EvalDatasetAndResultsFailCleanlyAndTheNextRunCompletes) {
  const std::string dir = TmpDir("eval_full");
  const std::string sweep = TinySweep(dir, 3);
  ASSERT_EQ(Stepover("dataset " + sweep + " --out " + dir + "/ref --quiet --threads 1").rc, 0);
  const uintmax_t total = TotalSize(dir + "/ref");

  // stepover eval --dataset renders the missing scenes into the dataset: the disk fills.
  Tmpfs disk(dir + "/disk", SizeFor(total, 0.5));
  ASSERT_MOUNTED(disk);
  const std::string ds = dir + "/disk/ds";
  const std::string eval = "eval " + sweep + " --dataset " + ds + " --out " + dir + "/eval --methods paper --no-plots "
                           "--quiet --threads 1";
  ExpectCleanError(Stepover(eval), ds + "/", "No space left on device");
  ExpectOnlyCompleteFiles(ds, dir + "/ref");
  ASSERT_TRUE(disk.Remount("size=8m", false));
  EXPECT_EQ(Stepover(eval).rc, 0);
  ExpectSameFiles(ds, dir + "/ref");

  // Its results folder fills: the files written are whole, the next run writes them all.
  Tmpfs small(dir + "/small", "size=4k");
  ASSERT_MOUNTED(small);
  const std::string out = dir + "/small/eval";
  const std::string eval_out = "eval " + sweep + " --dataset " + ds + " --out " + out + " --methods paper --no-plots "
                               "--quiet --threads 1";
  ExpectCleanError(Stepover(eval_out), out + "/", "No space left on device");
  // Timing columns differ from run to run: a file is whole when it parses (JSON) or has
  // as many lines as the undisturbed run's.
  for (const auto& [rel, bytes] : Files(out)) {
    EXPECT_EQ(rel.find(".tmp"), std::string::npos) << "temporary left: " << rel;
    if (rel.rfind(".eval_journal", 0) == 0) {
      // The resume journal (eval/eval_journal.h): whole lines only, each one JSON.
      if (rel == ".eval_journal.jsonl") {
        EXPECT_TRUE(bytes.empty() || bytes.back() == '\n') << "torn journal line";
        std::istringstream lines(bytes);
        for (std::string line; std::getline(lines, line);)
          EXPECT_FALSE(nlohmann::json::parse(line, nullptr, false).is_discarded()) << "journal line: " << line;
      }
      continue;
    }
    const std::string want = ReadFile(dir + "/eval/" + rel);
    if (fs::path(rel).extension() == ".json") {
      EXPECT_FALSE(nlohmann::json::parse(bytes, nullptr, false).is_discarded()) << rel << " is partial";
    } else {
      EXPECT_EQ(std::count(bytes.begin(), bytes.end(), '\n'), std::count(want.begin(), want.end(), '\n'))
          << rel << " is partial";
    }
  }
  ASSERT_TRUE(small.Remount("size=2m", false));
  EXPECT_EQ(Stepover(eval_out).rc, 0);
  for (const char* f : {"runs.csv", "runs.json", "summary.json", "report.md"}) EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
}

TEST(ReadOnly, EveryCommandFailsAtOnceAndAReadOnlyDatasetIsStillRead) {
  const std::string dir = TmpDir("read_only");
  const std::string scene = Scene(dir, "scene"), sweep = TinySweep(dir, 2);
  Tmpfs disk(dir + "/disk", "size=8m");
  ASSERT_MOUNTED(disk);
  ASSERT_EQ(Stepover("dataset " + sweep + " --out " + dir + "/disk/ds --quiet --threads 1").rc, 0);
  ASSERT_TRUE(disk.Remount("size=8m", true));
  const std::string ro = dir + "/disk";
  ExpectCleanError(Stepover("render " + scene + " --out " + ro + "/pair --quiet"), ro + "/pair",
                   "Read-only file system");
  ExpectCleanError(Stepover("render " + scene + " --out " + ro + " --quiet"), ro, "Read-only file system");
  ExpectCleanError(Stepover("dataset " + sweep + " --out " + ro + "/ds2 --quiet"), ro + "/ds2", "Read-only file system");
  ExpectCleanError(Stepover("dataset " + sweep + " --out " + ro + "/ds --quiet"), ro + "/ds", "Read-only file system");
  ExpectCleanError(Stepover("eval " + sweep + " --out " + ro + "/eval --methods paper --no-plots --quiet"),
                   ro + "/eval", "Read-only file system");
  EXPECT_FALSE(fs::exists(ro + "/pair"));
  // A complete dataset on a read-only disk is read as it is (no lock, no manifest written).
  const Result r = Stepover("eval " + sweep + " --dataset " + ro + "/ds --out " + dir + "/eval --methods paper "
                            "--no-plots --quiet --threads 1");
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(fs::exists(dir + "/eval/runs.csv"));
  // Writable again: the commands complete.
  ASSERT_TRUE(disk.Remount("size=8m", false));
  EXPECT_EQ(Stepover("render " + scene + " --out " + ro + "/pair --quiet").rc, 0);
  EXPECT_TRUE(fs::exists(ro + "/pair/truth.json"));
}

// The manifest lock held by the test: a dataset run blocks at its end, before its final
// scan, until released.
class HeldLock {
 public:
  explicit HeldLock(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    EXPECT_GE(fd_, 0) << path;
    EXPECT_EQ(::flock(fd_, LOCK_EX), 0);
  }
  ~HeldLock() { Release(); }
  void Release() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
};

// `stepover ARGS` in the background, its output into `log`.
pid_t Spawn(const std::string& args, const std::string& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const std::string cmd = std::string("exec ") + STEPOVER_BINARY + " " + args + " > " + log + " 2>&1";
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

int Wait(pid_t pid) {
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

bool WaitFor(const std::function<bool()>& done, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

TEST(Vanish, AFileDeletedBetweenShardsOrDuringARunIsCaughtAndRedone) {
  const std::string dir = TmpDir("vanish");
  const std::string sweep = TinySweep(dir, 3);
  ASSERT_EQ(Stepover("dataset " + sweep + " --out " + dir + "/ref --quiet --threads 1").rc, 0);
  const std::string ds = dir + "/ds";

  // Between shards: shard 0 of 2 (scenes 0 and 2) runs, a file of scene 0 goes, shard 1
  // runs: its manifest lists scene 0 as missing, not with the hash of a file that is gone.
  ASSERT_EQ(Stepover("dataset " + sweep + " --out " + ds + " --shard 0/2 --quiet --threads 1").rc, 0);
  fs::remove(ds + "/tiny_0/disp0.pfm");
  ASSERT_EQ(Stepover("dataset " + sweep + " --out " + ds + " --shard 1/2 --quiet --threads 1").rc, 0);
  nlohmann::json m = nlohmann::json::parse(ReadFile(ds + "/manifest.json"));
  EXPECT_EQ(m["complete"], 2);
  EXPECT_EQ(m["missing"], nlohmann::json::array({"tiny_0"}));
  ASSERT_EQ(Stepover("dataset " + sweep + " --out " + ds + " --shard 0/2 --quiet --threads 1").rc, 0);
  ExpectSameFiles(ds, dir + "/ref");

  // During a run: the run renders everything, then waits for the manifest lock (held
  // here) before its final scan; meanwhile a finished scene loses a file.
  fs::remove_all(ds);
  fs::create_directories(ds);
  {
    HeldLock lock(ds + "/.manifest.lock");
    const pid_t pid = Spawn("dataset " + sweep + " --out " + ds + " --quiet --threads 1", dir + "/run.log");
    const bool rendered = WaitFor([&] {
      for (int i = 0; i < 3; ++i)
        if (!fs::exists(ds + "/tiny_" + std::to_string(i) + "/" + kChecksumFile)) return false;
      return true;
    }, 60);
    EXPECT_TRUE(rendered);
    fs::remove(ds + "/tiny_1/left.png");
    lock.Release();
    Result r;
    r.rc = Wait(pid);
    r.out = ReadFile(dir + "/run.log");
    ExpectCleanError(r, ds + "/tiny_1", "vanished");
  }
  m = nlohmann::json::parse(ReadFile(ds + "/manifest.json"));
  EXPECT_EQ(m["missing"], nlohmann::json::array({"tiny_1"}));
  EXPECT_EQ(Stepover("dataset " + sweep + " --out " + ds + " --quiet --threads 1").rc, 0);
  ExpectSameFiles(ds, dir + "/ref");

  // eval --dataset: a scene that passes the check but cannot be read back (a file that
  // changed after its checksum was taken) is rendered again and restored; a deleted
  // file's scene is rendered and added again.
  WriteFileAtomic(ds + "/tiny_2/disp0.pfm", std::string("Pf\n1 1\n-1\n"));
  std::string sums = ReadFile(ds + "/tiny_2/" + kChecksumFile);
  const std::string old_hash = Sha256File(dir + "/ref/tiny_2/disp0.pfm");
  sums.replace(sums.find(old_hash), old_hash.size(), Sha256File(ds + "/tiny_2/disp0.pfm"));
  WriteFileAtomic(ds + "/tiny_2/" + kChecksumFile, sums);
  fs::remove(ds + "/tiny_0/calib.yml");
  const Result r = Stepover("eval " + sweep + " --dataset " + ds + " --out " + dir + "/eval --methods paper --no-plots "
                            "--threads 1");
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find(ds + "/tiny_2: rendered again"), std::string::npos) << r.out;
  ExpectSameFiles(ds, dir + "/ref");
}

TEST(TwoProcesses, OnOneDatasetFolderBothCompleteAndTheDatasetVerifies) {
  const std::string dir = TmpDir("two");
  const std::string sweep = TinySweep(dir, 4);
  ASSERT_EQ(Stepover("dataset " + sweep + " --out " + dir + "/ref --quiet --threads 1").rc, 0);

  // Two runs of the whole sweep at once: each scene is rendered by one, found complete
  // by the other (the scene locks), and no run removes the other's temporaries.
  const std::string ds = dir + "/ds";
  const pid_t a = Spawn("dataset " + sweep + " --out " + ds + " --quiet --threads 1", dir + "/a.log");
  const pid_t b = Spawn("dataset " + sweep + " --out " + ds + " --quiet --threads 1", dir + "/b.log");
  EXPECT_EQ(Wait(a), 0) << ReadFile(dir + "/a.log");
  EXPECT_EQ(Wait(b), 0) << ReadFile(dir + "/b.log");
  ExpectSameFiles(ds, dir + "/ref");
  EXPECT_EQ(nlohmann::json::parse(ReadFile(ds + "/manifest.json"))["complete"], 4);

  // A dataset run and an eval --dataset on an empty folder at once.
  const std::string ds2 = dir + "/ds2";
  const pid_t d = Spawn("dataset " + sweep + " --out " + ds2 + " --quiet --threads 1", dir + "/d.log");
  const pid_t e = Spawn("eval " + sweep + " --dataset " + ds2 + " --out " + dir + "/eval --methods paper --no-plots "
                        "--quiet --threads 1",
                        dir + "/e.log");
  EXPECT_EQ(Wait(d), 0) << ReadFile(dir + "/d.log");
  EXPECT_EQ(Wait(e), 0) << ReadFile(dir + "/e.log");
  ExpectSameFiles(ds2, dir + "/ref");
  const std::string csv = ReadFile(dir + "/eval/runs.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 5);  // header + 4 runs
}

}  // namespace faults_test
}  // namespace
}  // namespace stepover::eval
