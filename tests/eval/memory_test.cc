// Eval's peak memory does not grow with the sweep's size (issue 14): batches bound the
// pairs in memory, scenes are expanded per batch, runs.json is written run by run. Peak
// RSS (wait4's ru_maxrss) of `stepover eval` over 200 and 2000 tiny pairs (40x30, spp 1,
// the paper method) grows by what the run table keeps per run for the report (a few KB:
// factors, figures, stage times), never by a pair's images (a 40x30 pair's images and
// ground truth alone are over 40 KB). Measured: +4.6 to +10 MB over 1800 more pairs, i.e.
// 3-6 KB per run, on a loaded machine; 15 MB at 40x30 before the streaming, 80 MB with a
// 2000-level grid. The bound is per run: 8 KiB.
// Not under AddressSanitizer: its quarantine holds freed memory, so RSS grows anyway.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define STEPOVER_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define STEPOVER_ASAN 1
#endif

namespace stepover {
namespace {
namespace memory_test {
namespace fs = std::filesystem;
using json = nlohmann::json;

// Peak RSS (KiB) of `stepover ARGS`; -1 when it did not exit 0.
long PeakRssKb(const std::vector<std::string>& args) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  rusage u{};
  if (::wait4(pid, &status, 0, &u) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) return -1;
  return u.ru_maxrss;
}

TEST(EvalMemory, PeakRssDoesNotGrowWithTheSweep) {
#ifdef STEPOVER_ASAN
  GTEST_SKIP() << "RSS under AddressSanitizer includes its quarantine";
#endif
  const char* t = std::getenv("STEPOVER_TEST_TMP");
  const fs::path dir = fs::path(t ? t : "/tmp") / "eval_memory_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  json s = json::parse(ReadFile(std::string(STEPOVER_SOURCE_DIR) + "/scenes/paper_box.json"));
  s.erase("description");
  s["camera"]["width"] = 40, s["camera"]["height"] = 30;
  s["camera"]["fx"] = 38.0, s["camera"]["fy"] = 38.0;
  s["camera"]["cx"] = 19.5, s["camera"]["cy"] = 14.5;
  s["render"]["spp"] = 1;
  WriteFileAtomic((dir / "base.json").string(), s.dump(1));
  long rss[2] = {0, 0};
  const int sizes[2] = {200, 2000};
  for (int i = 0; i < 2; ++i) {
    const std::string name = "mem" + std::to_string(sizes[i]);
    const std::string sweep = (dir / (name + ".json")).string();
    WriteFileAtomic(sweep, json{{"name", name}, {"base", "base.json"},
                                {"random", {{"count", sizes[i]}, {"ranges", {{"boxes[0].yaw", {0, 90}}}}}}}.dump());
    rss[i] = PeakRssKb({STEPOVER_BINARY, "eval", sweep, "--out", (dir / name).string(), "--methods", "paper",
                        "--no-plots", "--quiet", "--threads", "2"});
    ASSERT_GT(rss[i], 0) << "stepover eval " << sweep << " failed";
    // Every pair was measured.
    const json summary = json::parse(ReadFile((dir / name / "summary.json").string()));
    EXPECT_EQ(summary["num_runs"].get<int>(), sizes[i]);
  }
  std::printf("peak RSS: %ld KiB at %d pairs, %ld KiB at %d pairs (+%.1f MiB)\n", rss[0], sizes[0], rss[1], sizes[1],
              (rss[1] - rss[0]) / 1024.0);
  const double kib_per_run = double(rss[1] - rss[0]) / (sizes[1] - sizes[0]);
  EXPECT_LT(kib_per_run, 8.0) << "peak RSS grew by " << (rss[1] - rss[0]) / 1024.0 << " MiB for 10x the pairs ("
                              << kib_per_run << " KiB per run)";
  fs::remove_all(dir);
}

}  // namespace memory_test
}  // namespace
}  // namespace stepover
