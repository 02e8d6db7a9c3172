// The CI gates: `stepover eval` on a sweep, then `stepover check` against the goals'
// bounds -> exit 0 (a goal not met yet is a known gap, reported, eval/check.h):
//   CiCheck (eval/ci_check): scenes/sweeps/ci_small.json (paper_box's rig, 8 pairs, seconds)
//     against eval/bounds/ci_small.json, and the outputs the contract promises are there;
//   CiBroad (eval/ci_broad_check, label accuracy): scenes/sweeps/ci_broad.json (24 new
//     draws from the broad sweep's space, about a minute on 2 cores) against
//     eval/bounds/ci.json.
#include <cstdlib>
#include <filesystem>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"

namespace {
namespace ci_check_test {
namespace fs = std::filesystem;

// `stepover check` of DIR's summary against BOUNDS (relative to the source tree): exit 0.
void ExpectBoundsHold(const fs::path& dir, const std::string& bounds) {
  const std::string check = std::string(STEPOVER_BINARY) + " check " + (dir / "summary.json").string() +
                            " --bounds " + STEPOVER_SOURCE_DIR + "/" + bounds + " > " + (dir / "check.txt").string();
  const int rc = std::system(check.c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 0) << stepover::ReadFile((dir / "check.txt").string());
  std::printf("%s", stepover::ReadFile((dir / "check.txt").string()).c_str());
}

TEST(CiCheck, SmallSweepMeetsTheProjectBounds) {
  const char* t = std::getenv("STEPOVER_TEST_TMP");
  const fs::path dir = fs::path(t ? t : "/tmp") / "ci_check";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string bin = STEPOVER_BINARY, src = STEPOVER_SOURCE_DIR;
  const std::string eval = bin + " eval " + src + "/scenes/sweeps/ci_small.json --out " + dir.string() +
                           " --threads 2 --quiet";
  ASSERT_EQ(std::system(eval.c_str()), 0) << eval;
  for (const char* f : {"runs.csv", "runs.json", "summary.json", "report.md", "contact_sheet.png",
                        "plots/error_vs_noise.png", "plots/error_vs_lighting.png", "plots/reliability.png"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  // The reliability plot's data: 99 nominal coverages, robust's observed coverage per axis
  // non-decreasing in it, from 0..1 (8 runs: steps of 1/8).
  {
    std::ifstream dat(dir / "plots/reliability.dat");
    std::string line;
    int rows = 0;
    double prev[3] = {0, 0, 0};
    while (std::getline(dat, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream ss(line);
      double p, z, obs[3];
      ASSERT_TRUE(ss >> p >> z >> obs[0] >> obs[1] >> obs[2]) << line;
      for (int a = 0; a < 3; ++a) {
        EXPECT_GE(obs[a], prev[a]) << line;
        EXPECT_LE(obs[a], 1.0) << line;
        EXPECT_NEAR(obs[a] * 8, std::round(obs[a] * 8), 1e-4) << line;
        prev[a] = obs[a];
      }
      if (++rows == 68) {
        EXPECT_NEAR(z, 0.994, 0.001) << line;  // P(|N| <= 0.994) = 0.68
      }
    }
    EXPECT_EQ(rows, 99);
  }
  const nlohmann::json s = nlohmann::json::parse(stepover::ReadFile((dir / "summary.json").string()));
  EXPECT_EQ(s["num_pairs"], 8);
  EXPECT_EQ(s["num_runs"], 16);
  EXPECT_TRUE(s["overall"].contains("paper"));
  EXPECT_TRUE(s["overall"].contains("robust"));
  EXPECT_FALSE(s["environment"]["git_revision"].get<std::string>().empty());
  ExpectBoundsHold(dir, "eval/bounds/ci_small.json");
}

TEST(CiBroad, BroadDrawsMeetTheGoalsOrTheirKnownGaps) {
  const char* t = std::getenv("STEPOVER_TEST_TMP");
  const fs::path dir = fs::path(t ? t : "/tmp") / "ci_broad_check";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string eval = std::string(STEPOVER_BINARY) + " eval " + STEPOVER_SOURCE_DIR +
                           "/scenes/sweeps/ci_broad.json --out " + dir.string() + " --threads 2 --quiet --no-plots";
  ASSERT_EQ(std::system(eval.c_str()), 0) << eval;
  const nlohmann::json s = nlohmann::json::parse(stepover::ReadFile((dir / "summary.json").string()));
  EXPECT_EQ(s["num_runs"], 48);
  ExpectBoundsHold(dir, "eval/bounds/ci.json");
}

}  // namespace ci_check_test
}  // namespace
