// `stepover dataset` as a Slurm array job on a real (one-node) cluster (issue 13):
// `sbatch --array=0-3 --wait` renders a tiny sweep in four shards, and the merged folder
// is complete and byte-identical to a one-process run; a shard killed (kill -9) while it
// renders fails the array, and the resubmitted array redoes only that shard's unfinished
// scenes, byte-identical again.
//
// The cluster is the CTest fixture eval/slurm_cluster_start / _stop (scripts/slurm-local.sh,
// STEPOVER_SLURM_DIR and SLURM_CONF set by eval/CMakeLists.txt). It needs root and Debian's
// slurm-wlm and munge: `scripts/test.sh slurm` installs them and runs this test.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "eval/dataset.h"
#include "eval/sweep.h"
#include "tests/run_stepover.h"

namespace stepover::eval {
namespace {
namespace slurm_dataset_test {
namespace fs = std::filesystem;

constexpr int kScenes = 12;  // 3 per shard
constexpr int kShards = 4;
constexpr int kKilledShard = 2;

// Runs a shell command; stdout and stderr in the result, its exit code in *rc.
std::string Shell(const std::string& cmd, int* rc) {
  std::string out;
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!p) {
    *rc = -1;
    return out;
  }
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int status = ::pclose(p);
  *rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

// Empty when sbatch can reach a running cluster; else what to do about it.
std::string ClusterProblem() {
  const std::string how =
      " Run `scripts/test.sh slurm` as root (it installs slurm-wlm and munge, then runs ctest -L slurm, "
      "which starts the one-node cluster of scripts/slurm-local.sh as the fixture eval/slurm_cluster_start).";
  if (::geteuid() != 0) return "the Slurm test must run as root (the one-node cluster's daemons run as root)." + how;
  int rc;
  Shell("command -v sbatch && command -v munged", &rc);
  if (rc != 0) return "Slurm is not installed: apt-get install -y --no-install-recommends slurm-wlm munge." + how;
  const char* conf = std::getenv("SLURM_CONF");
  if (!conf) return "SLURM_CONF is not set: run this test through ctest." + how;
  if (!fs::exists(conf)) return std::string("the cluster is not running (no ") + conf + ")." + how;
  const std::string out = Shell("sinfo -h -o %T", &rc);
  if (rc != 0 || out.find("idle") == std::string::npos)
    return "no idle node on the cluster of SLURM_CONF=" + std::string(conf) + " (sinfo: " + out + ")." + how;
  return "";
}

fs::path TestDir() {
  const char* t = std::getenv("STEPOVER_TEST_TMP");
  return fs::path(t ? t : "/tmp") / "slurm_dataset";
}

// The sweep: 12 scenes of 160x120 at spp 1 (a fraction of a second each).
std::string WriteSweep(const fs::path& dir) {
  nlohmann::json base = nlohmann::json::parse(ReadFile(std::string(STEPOVER_SOURCE_DIR) + "/scenes/paper_box.json"));
  base["camera"]["width"] = 160, base["camera"]["height"] = 120;
  base["camera"]["fx"] = 150.0, base["camera"]["fy"] = 150.0;
  base["camera"]["cx"] = 79.5, base["camera"]["cy"] = 59.5;
  base["render"]["spp"] = 1;
  WriteFileAtomic((dir / "base.json").string(), base.dump(1));
  nlohmann::json yaw = nlohmann::json::array();
  for (int i = 0; i < kScenes; ++i) yaw.push_back(7.5 * i);
  const nlohmann::json sweep = {{"name", "slurm"}, {"base", "base.json"}, {"grid", {{"boxes[0].yaw", yaw}}}};
  WriteFileAtomic((dir / "sweep.json").string(), sweep.dump(1));
  return (dir / "sweep.json").string();
}

// The batch script: records its pid (exec keeps it) so that the test can kill the shard.
std::string WriteJobScript(const fs::path& dir) {
  const std::string path = (dir / "dataset_job.sh").string();
  WriteFileAtomic(path,
                  "#!/bin/sh\n"
                  "# $1 stepover, $2 sweep, $3 dataset folder, $4 folder for the task's pid\n"
                  "echo $$ > \"$4/$SLURM_ARRAY_TASK_ID.pid\"\n"
                  "exec \"$1\" dataset \"$2\" --out \"$3\" --threads 1 --quiet\n");
  fs::permissions(path, fs::perms::owner_all);
  return path;
}

// Every regular file under `dir` (hidden ones too), by relative path -> bytes.
std::map<std::string, std::string> Tree(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).string()] = ReadFile(e.path().string());
  return files;
}

void ExpectSameTree(const fs::path& got, const fs::path& want) {
  const auto a = Tree(got), b = Tree(want);
  std::vector<std::string> only_got, only_want, differ;
  for (const auto& [f, bytes] : a) {
    const auto it = b.find(f);
    if (it == b.end()) only_got.push_back(f);
    else if (it->second != bytes) differ.push_back(f);
  }
  for (const auto& [f, bytes] : b)
    if (!a.count(f)) only_want.push_back(f);
  auto list = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& f : v) s += " " + f;
    return s;
  };
  EXPECT_TRUE(only_got.empty()) << got << " has files the one-process run has not:" << list(only_got);
  EXPECT_TRUE(only_want.empty()) << got << " lacks:" << list(only_want);
  EXPECT_TRUE(differ.empty()) << "bytes differ from the one-process run:" << list(differ);
  EXPECT_GE(a.size(), kScenes * (PairFiles().size() + 1)) << "the pair's files and a checksum list per scene";
}

std::string SceneName(int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "slurm_%02d", index);
  return buf;
}

// The manifest says every scene is there, and each scene folder passes `sha256sum -c`.
void ExpectComplete(const fs::path& dir) {
  const nlohmann::json m = nlohmann::json::parse(ReadFile((dir / "manifest.json").string()));
  EXPECT_EQ(m["num_scenes"], kScenes);
  EXPECT_EQ(m["complete"], kScenes);
  EXPECT_TRUE(m["missing"].empty()) << m["missing"].dump();
  for (int i = 0; i < kScenes; ++i) {
    EXPECT_EQ(m["scenes"][i]["name"], SceneName(i));
    EXPECT_TRUE(SceneComplete(dir.string(), SceneName(i), i, false)) << SceneName(i);
    int rc;
    const std::string out =
        Shell("cd '" + (dir / SceneName(i)).string() + "' && sha256sum -c --quiet " + kChecksumFile, &rc);
    EXPECT_EQ(rc, 0) << SceneName(i) << ": " << out;
  }
}

struct TaskLog {
  int shard = -1, count = -1, rendered = -1, skipped = -1;
  std::string text;
};

// The summary line each array task's `stepover dataset` prints, from its Slurm output.
std::map<int, TaskLog> TaskLogs(const fs::path& log_dir) {
  static const std::regex line(
      R"(dataset slurm: shard (\d+)/(\d+) \(slurm\): \d+ of \d+ scenes; rendered (\d+) \(\d+ partial redone\), skipped (\d+))");
  std::map<int, TaskLog> logs;
  for (const auto& e : fs::directory_iterator(log_dir)) {
    TaskLog t;
    t.text = ReadFile(e.path().string());
    std::smatch m;
    if (std::regex_search(t.text, m, line)) {
      t.shard = std::stoi(m[1]), t.count = std::stoi(m[2]);
      t.rendered = std::stoi(m[3]), t.skipped = std::stoi(m[4]);
    }
    logs[t.shard] = t;
  }
  return logs;
}

class SlurmDataset : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    problem_ = new std::string(ClusterProblem());
    if (!problem_->empty()) return;
    fs::remove_all(TestDir());
    fs::create_directories(TestDir());
    sweep_ = new std::string(WriteSweep(TestDir()));
    job_ = new std::string(WriteJobScript(TestDir()));
    // The one-process reference, on two threads.
    int rc;
    const std::string out = test_util::RunStepover(
        "dataset " + *sweep_ + " --out " + (TestDir() / "one_process").string() + " --threads 2 --quiet", &rc,
        test_util::Stderr::kCapture);
    if (rc != 0) *problem_ = "the one-process run failed: " + out;
  }
  void SetUp() override {
    if (!problem_->empty()) GTEST_FAIL() << *problem_;
  }

  // The sbatch command line of the four-shard array job that renders into `out`; Slurm's
  // output of each task goes to RUN_logs/, the pid files to RUN_pids/. --oversubscribe:
  // the four tasks run at once on two cores (slurm-local.sh's partition allows it).
  static std::string Sbatch(const std::string& run, const fs::path& out) {
    const fs::path d = TestDir();
    for (const char* sub : {"_logs", "_pids"}) fs::create_directories(d / (run + sub));
    auto q = [](const std::string& s) { return "'" + s + "'"; };
    return "sbatch --array=0-" + std::to_string(kShards - 1) + " --wait --parsable --job-name=stepover-" + run +
           " --time=10 --cpus-per-task=1 --oversubscribe --chdir=" + q(d.string()) + " --output=" +
           q((d / (run + "_logs")).string() + "/%A_%a.out") + " " + q(*job_) + " " + q(STEPOVER_BINARY) + " " +
           q(*sweep_) + " " + q(out.string()) + " " + q((d / (run + "_pids")).string());
  }

  static std::string* problem_;
  static std::string* sweep_;
  static std::string* job_;
};
std::string* SlurmDataset::problem_ = nullptr;
std::string* SlurmDataset::sweep_ = nullptr;
std::string* SlurmDataset::job_ = nullptr;

TEST_F(SlurmDataset, ArrayJobMatchesOneProcess) {
  int rc;
  const std::string out = Shell(Sbatch("array", TestDir() / "array"), &rc);
  ASSERT_EQ(rc, 0) << out;
  const auto logs = TaskLogs(TestDir() / "array_logs");
  ASSERT_EQ(logs.size(), size_t(kShards));
  for (int k = 0; k < kShards; ++k) {
    ASSERT_TRUE(logs.count(k)) << "no task ran shard " << k;
    EXPECT_EQ(logs.at(k).count, kShards) << logs.at(k).text;
    EXPECT_EQ(logs.at(k).rendered, kScenes / kShards) << logs.at(k).text;
  }
  ExpectComplete(TestDir() / "array");
  ExpectSameTree(TestDir() / "array", TestDir() / "one_process");
}

TEST_F(SlurmDataset, KilledShardIsResubmittedAndCompletes) {
  const fs::path dir = TestDir() / "killed";
  const std::vector<int> killed_scenes = ShardIndices(kScenes, kKilledShard, kShards);
  ASSERT_EQ(killed_scenes.size(), 3u);
  auto done = [&] {
    int n = 0;
    for (int i : killed_scenes) n += fs::exists(dir / SceneName(i) / kChecksumFile);
    return n;
  };

  // Submit in the background; kill -9 shard 2 once it has finished its first scene.
  FILE* sbatch = ::popen((Sbatch("killed", dir) + " 2>&1").c_str(), "r");
  ASSERT_NE(sbatch, nullptr);
  const fs::path pid_file = TestDir() / "killed_pids" / (std::to_string(kKilledShard) + ".pid");
  std::string killed;  // the pid, once killed
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
    const int n = done();
    if (n == int(killed_scenes.size())) break;
    const std::string pid = fs::exists(pid_file) ? ReadFile(pid_file.string()) : "";
    if (n >= 1 && !pid.empty()) {
      EXPECT_EQ(::kill(std::stoi(pid), SIGKILL), 0) << "kill -9 " << pid;
      killed = pid;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, sbatch)) > 0) out.append(buf, n);
  const int status = ::pclose(sbatch);
  ASSERT_FALSE(killed.empty()) << "shard " << kKilledShard << " finished (or never started) before it could be killed: "
                               << out;
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) != 0) << "sbatch --wait should report the killed task: " << out;

  // The killed shard left scenes undone, and the manifest (the other shards') lists them.
  int done_at_kill = 0;
  std::vector<std::string> undone;
  for (int i : killed_scenes) {
    if (SceneComplete(dir.string(), SceneName(i), i, false)) ++done_at_kill;
    else undone.push_back(SceneName(i));
  }
  ASSERT_GE(done_at_kill, 1);
  ASSERT_LT(done_at_kill, int(killed_scenes.size()));
  const nlohmann::json m = nlohmann::json::parse(ReadFile((dir / "manifest.json").string()));
  for (const auto& name : undone)
    EXPECT_NE(std::find(m["missing"].begin(), m["missing"].end(), name), m["missing"].end()) << name << " not missing";
  EXPECT_GE(m["complete"], kScenes - int(killed_scenes.size())) << m["missing"].dump();

  // Resubmitted, only the killed shard renders (what it had not finished), and the
  // dataset is complete and the same bytes as one process's.
  int rc;
  out = Shell(Sbatch("resubmitted", dir), &rc);
  ASSERT_EQ(rc, 0) << out;
  const auto logs = TaskLogs(TestDir() / "resubmitted_logs");
  ASSERT_EQ(logs.size(), size_t(kShards));
  for (int k = 0; k < kShards; ++k) {
    ASSERT_TRUE(logs.count(k)) << "no task ran shard " << k;
    const int redo = k == kKilledShard ? int(killed_scenes.size()) - done_at_kill : 0;
    EXPECT_EQ(logs.at(k).rendered, redo) << logs.at(k).text;
    EXPECT_EQ(logs.at(k).skipped, kScenes / kShards - redo) << logs.at(k).text;
  }
  ExpectComplete(dir);
  ExpectSameTree(dir, TestDir() / "one_process");
}

}  // namespace slurm_dataset_test
}  // namespace
}  // namespace stepover::eval
