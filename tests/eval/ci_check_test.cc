// The CI gate: `stepover eval` on the small sweep (2 cores, under a minute), then
// `stepover check` against the project's own bounds (eval/bounds/ci.json) -> exit 0;
// and the outputs the contract promises are there.
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"

namespace {
namespace fs = std::filesystem;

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
                        "plots/error_vs_noise.png", "plots/error_vs_lighting.png"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  const nlohmann::json s = nlohmann::json::parse(stepover::ReadFile((dir / "summary.json").string()));
  EXPECT_EQ(s["num_pairs"], 8);
  EXPECT_EQ(s["num_runs"], 16);
  EXPECT_TRUE(s["overall"].contains("paper"));
  EXPECT_TRUE(s["overall"].contains("robust"));
  EXPECT_FALSE(s["environment"]["git_revision"].get<std::string>().empty());
  const std::string check = bin + " check " + (dir / "summary.json").string() + " --bounds " + src +
                            "/eval/bounds/ci.json > " + (dir / "check.txt").string();
  const int rc = std::system(check.c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 0) << stepover::ReadFile((dir / "check.txt").string());
}

}  // namespace
