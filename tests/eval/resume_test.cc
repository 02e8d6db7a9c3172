// Resumable `stepover eval` (issue 14, eval/eval_journal.h): an eval killed with SIGKILL
// at random points and started again with the same --out keeps the runs it had
// journaled (they are not measured again) and ends with the runs.csv and runs.json of an
// uninterrupted run, timing columns aside. Tiny scenes (96x72, spp 1) keep it short.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "eval/eval_journal.h"
#include "tests/run_stepover.h"

namespace stepover::eval {
namespace {
namespace resume_test {
namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

std::string TmpDir(const std::string& name) {
  const char* t = std::getenv("STEPOVER_TEST_TMP");
  const fs::path p = fs::path(t ? t : "/tmp") / ("resume_test_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

// A sweep of `n` tiny scenes (box yaw 0, 7, 14, ...) in `dir`.
std::string TinySweep(const std::string& dir, int n) {
  json s = json::parse(ReadFile(std::string(STEPOVER_SOURCE_DIR) + "/scenes/paper_box.json"));
  s.erase("description");
  s["camera"]["width"] = 96, s["camera"]["height"] = 72;
  s["camera"]["fx"] = 90.0, s["camera"]["fy"] = 90.0;
  s["camera"]["cx"] = 47.5, s["camera"]["cy"] = 35.5;
  s["render"]["spp"] = 1;
  WriteFileAtomic(dir + "/tiny_base.json", s.dump(1));
  json yaw = json::array();
  for (int i = 0; i < n; ++i) yaw.push_back(7.0 * i);
  WriteFileAtomic(dir + "/tiny.json", json{{"name", "tiny"}, {"base", "tiny_base.json"}, {"grid", {{"boxes[0].yaw", yaw}}}}.dump());
  return dir + "/tiny.json";
}

std::vector<std::string> EvalArgs(const std::string& sweep, const std::string& out) {
  return {STEPOVER_BINARY, "eval", sweep, "--out", out, "--batch", "2", "--samples", "3", "--quiet", "--threads", "2"};
}

std::set<int> CompletePairs(const std::string& out, int methods);

// Runs `args`; with `kill_at` >= 0, kills it with SIGKILL once the journal in `out` holds
// `kill_at` complete pairs, `delay` later. The exit code, or -SIGKILL when it was killed.
int RunEval(const std::vector<std::string>& args, const std::string& out = "", int kill_at = -1,
            std::chrono::milliseconds delay = std::chrono::milliseconds(0)) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    if (!std::freopen("/dev/null", "w", stderr)) ::_exit(126);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  if (kill_at >= 0) {
    for (;;) {
      if (::waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      if (static_cast<int>(CompletePairs(out, 2).size()) >= kill_at) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    std::this_thread::sleep_for(delay);
    ::kill(pid, SIGKILL);
  }
  ::waitpid(pid, &status, 0);
  if (WIFSIGNALED(status)) return -WTERMSIG(status);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// runs.csv without its timing columns (ms_*).
std::string CsvWithoutTimings(const std::string& csv) {
  std::istringstream in(csv);
  std::string line, out;
  std::vector<bool> keep;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::string cell;
    bool quoted = false;
    for (char c : line) {
      if (c == '"') quoted = !quoted;
      if (c == ',' && !quoted) cells.push_back(cell), cell.clear();
      else cell += c;
    }
    cells.push_back(cell);
    if (keep.empty())
      for (const auto& c : cells) keep.push_back(c.rfind("ms_", 0) != 0);
    for (size_t i = 0; i < cells.size(); ++i)
      if (i >= keep.size() || keep[i]) out += cells[i] + ",";
    out += "\n";
  }
  return out;
}

// runs.json without its timings.
json RunsWithoutTimings(const std::string& path) {
  json j = json::parse(ReadFile(path));
  for (auto& r : j["runs"]) r.erase("stage_ms"), r.erase("total_ms"), r.erase("render_ms");
  return j;
}

// Scene indices whose every method's run the journal holds.
std::set<int> CompletePairs(const std::string& out, int methods) {
  std::map<int, std::set<std::string>> by_index;
  const std::string path = EvalJournal::JournalPath(out);
  if (!fs::exists(path)) return {};
  std::istringstream in(ReadFile(path));
  std::string line;
  bool first = true;
  while (std::getline(in, line)) {
    const json j = json::parse(line, nullptr, false);
    if (j.is_discarded()) break;  // a torn last line
    if (!first) by_index[j["index"].get<int>()].insert(j["method"].get<std::string>());
    first = false;
  }
  std::set<int> done;
  for (const auto& [i, m] : by_index)
    if (static_cast<int>(m.size()) == methods) done.insert(i);
  return done;
}

constexpr int kPairs = 10;

TEST(Resume, KilledAtRandomPointsTheEvalEndsWithTheUninterruptedResults) {
  const std::string dir = TmpDir("kills");
  const std::string sweep = TinySweep(dir, kPairs);
  ASSERT_EQ(RunEval(EvalArgs(sweep, dir + "/ref")), 0);
  EXPECT_FALSE(fs::exists(EvalJournal::JournalPath(dir + "/ref"))) << "the journal outlives a finished eval";
  const std::string want_csv = CsvWithoutTimings(ReadFile(dir + "/ref/runs.csv"));
  const json want_runs = RunsWithoutTimings(dir + "/ref/runs.json");

  std::mt19937 rng(14);
  int mid_run_kills = 0;
  for (int round = 0; round < 3; ++round) {
    const std::string out = dir + "/out" + std::to_string(round);
    // One to three kills, each at a random point: once a random number of pairs is
    // journaled (the run's progress), a random 0-40 ms later (inside a batch's work).
    const int kills = 1 + round;
    size_t journaled_before = 0;
    bool finished = false;
    for (int k = 0; k < kills && !finished; ++k) {
      const int at = std::uniform_int_distribution<int>(static_cast<int>(journaled_before), kPairs - 1)(rng);
      const auto delay = std::chrono::milliseconds(std::uniform_int_distribution<int>(0, 40)(rng));
      const int rc = RunEval(EvalArgs(sweep, out), out, at, delay);
      if (rc != -SIGKILL) {
        EXPECT_EQ(rc, 0);
        finished = true;  // it finished first
        break;
      }
      const std::set<int> done = CompletePairs(out, 2);
      EXPECT_GE(done.size(), journaled_before) << "a kill lost journaled runs";
      if (done.size() < static_cast<size_t>(kPairs)) ++mid_run_kills;
      journaled_before = done.size();
    }
    if (!finished) {
      ASSERT_EQ(RunEval(EvalArgs(sweep, out)), 0) << "round " << round;
      // The runs journaled before were read back, not measured again.
      const json summary = json::parse(ReadFile(out + "/summary.json"));
      EXPECT_EQ(summary["timing"]["resumed_runs"].get<int>(), static_cast<int>(2 * journaled_before))
          << "round " << round;
    }
    EXPECT_EQ(CsvWithoutTimings(ReadFile(out + "/runs.csv")), want_csv) << "round " << round;
    EXPECT_EQ(RunsWithoutTimings(out + "/runs.json"), want_runs) << "round " << round;
    EXPECT_EQ(ReadFile(out + "/contact_sheet.png"), ReadFile(dir + "/ref/contact_sheet.png")) << "round " << round;
    EXPECT_FALSE(fs::exists(EvalJournal::JournalPath(out)));
    EXPECT_FALSE(fs::exists(EvalJournal::SamplesDir(out)));
  }
  EXPECT_GE(mid_run_kills, 3) << "too few kills landed mid-run to test anything";
}

// A journal torn in its last line (a kill during the write) loses that run only; one of
// another sweep is discarded, not mixed in.
TEST(Resume, TornJournalAndAnotherSweepsJournal) {
  const std::string dir = TmpDir("torn");
  const std::string sweep = TinySweep(dir, 8);
  ASSERT_EQ(RunEval(EvalArgs(sweep, dir + "/ref")), 0);
  const std::string want_csv = CsvWithoutTimings(ReadFile(dir + "/ref/runs.csv"));

  // A journal as an eval killed after its first batch leaves it, its last line torn.
  const std::string out = dir + "/out";
  const std::string other = dir + "/other.json";
  // An eval killed as soon as its first batch is journaled.
  for (int attempt = 0; attempt < 5 && CompletePairs(out, 2).size() < 2; ++attempt) {
    fs::remove_all(out);
    RunEval(EvalArgs(sweep, out), out, 2);
  }
  ASSERT_GE(CompletePairs(out, 2).size(), 2u);
  std::string text = ReadFile(EvalJournal::JournalPath(out));
  text.resize(text.size() - 7);  // the last line torn
  WriteFileAtomic(EvalJournal::JournalPath(out), text);
  const size_t whole = CompletePairs(out, 2).size();
  ASSERT_EQ(RunEval(EvalArgs(sweep, out)), 0);
  EXPECT_EQ(CsvWithoutTimings(ReadFile(out + "/runs.csv")), want_csv);
  EXPECT_EQ(json::parse(ReadFile(out + "/summary.json"))["timing"]["resumed_runs"].get<int>(), static_cast<int>(2 * whole));

  // A journal written for another sweep (other yaws) into the same folder: discarded.
  json s2 = json::parse(ReadFile(sweep));
  s2["grid"]["boxes[0].yaw"] = {3.0, 5.0, 7.0, 9.0, 11.0, 13.0, 15.0, 17.0};
  s2["base"] = dir + "/tiny_base.json";
  WriteFileAtomic(other, s2.dump());
  const std::string out2 = dir + "/out2";
  for (int attempt = 0; attempt < 5 && CompletePairs(out2, 2).empty(); ++attempt) {
    fs::remove_all(out2);
    RunEval(EvalArgs(other, out2), out2, 2);
  }
  ASSERT_FALSE(CompletePairs(out2, 2).empty());
  ASSERT_FALSE(fs::exists(out2 + "/runs.csv"));
  ASSERT_EQ(RunEval(EvalArgs(sweep, out2)), 0);
  EXPECT_EQ(CsvWithoutTimings(ReadFile(out2 + "/runs.csv")), want_csv);
  EXPECT_EQ(json::parse(ReadFile(out2 + "/summary.json"))["timing"]["resumed_runs"].get<int>(), 0);
}

// Two evals on one --out: the second fails at once (exit 2) naming the folder; the
// first completes.
TEST(Resume, SecondEvalOnTheSameOutFailsAtOnce) {
  const std::string dir = TmpDir("two");
  const std::string sweep = TinySweep(dir, 2);
  const std::string out = dir + "/out";
  fs::create_directories(out);
  EvalJournal held(out, "held");  // as a running eval holds it
  int rc = 0;
  const std::string msg = test_util::RunStepover("eval " + sweep + " --out " + out + " --quiet", &rc,
                                                 test_util::Stderr::kCapture);
  EXPECT_EQ(rc, 2) << msg;
  EXPECT_NE(msg.find("no other stepover eval is writing"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(out + "/runs.csv"));
}

}  // namespace resume_test
}  // namespace
}  // namespace stepover::eval
