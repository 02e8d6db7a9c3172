// Where the program finds its data and what revision it reports (issue 11): no source
// path compiled into the binary, the data folder found at run time from the executable's
// path, the git revision stamped at build time and printed by `stepover --version`.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/error.h"

namespace stepover {
namespace {
namespace environment_test {
namespace fs = std::filesystem;

std::string RunCommand(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return out;
  char buf[256];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  ::pclose(p);
  while (!out.empty() && out.back() == '\n') out.pop_back();
  return out;
}

#if defined(__SANITIZE_ADDRESS__)
#define STEPOVER_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define STEPOVER_TEST_ASAN 1
#endif
#endif

TEST(Environment, NoSourcePathInTheBinary) {
#ifdef STEPOVER_TEST_ASAN
  // AddressSanitizer's global-variable metadata names each global's source file in full
  // (clang 14 does not apply -ffile-prefix-map to it); the property is the shipped
  // binary's, which the release tests check.
  GTEST_SKIP() << "an AddressSanitizer build names its sources in the globals' metadata";
#endif
  const std::string bytes = ReadFile(STEPOVER_BINARY);
  ASSERT_GT(bytes.size(), 100000u);
  const std::string src = fs::canonical(STEPOVER_SOURCE_DIR).string();
  EXPECT_EQ(bytes.find(src), std::string::npos) << "the stepover binary holds the source path " << src;
  EXPECT_EQ(bytes.find(STEPOVER_SOURCE_DIR), std::string::npos);
}

TEST(Environment, VersionPrintsTheBuildRevision) {
  const std::string head = RunCommand("git -C \"" STEPOVER_SOURCE_DIR "\" rev-parse --short=12 HEAD 2>/dev/null");
  const std::string version = RunCommand(std::string(STEPOVER_BINARY) + " --version");
  EXPECT_EQ(version.rfind("stepover ", 0), 0u) << version;
  EXPECT_NE(version.find(BuildRevision()), std::string::npos) << version;
  if (head.empty()) GTEST_SKIP() << "not a git checkout";
  // The binary was built from this checkout: its stamp names HEAD (-dirty or not).
  EXPECT_NE(std::string(BuildRevision()).find(head), std::string::npos) << BuildRevision() << " vs HEAD " << head;
}

TEST(Environment, DataDirFromTheExecutablesBuildTree) {
  // This test binary lives in the build tree: the data folder is the source tree, found
  // from the build tree's CMakeCache.txt, whatever the working folder.
  const fs::path cwd = fs::current_path();
  fs::current_path(fs::temp_directory_path());
  ::unsetenv("STEPOVER_DATA_DIR");
  const std::string dir = DataDir();
  fs::current_path(cwd);
  EXPECT_TRUE(fs::equivalent(dir, STEPOVER_SOURCE_DIR)) << dir;
  EXPECT_TRUE(fs::exists(fs::path(dir) / "eval/bounds/ci.json"));
}

TEST(Environment, DataDirFromTheEnvironment) {
  const char* t = std::getenv("STEPOVER_TEST_TMP");
  const fs::path d = fs::path(t ? t : "/tmp") / "environment_test_data";
  fs::remove_all(d);
  ::setenv("STEPOVER_DATA_DIR", d.c_str(), 1);
  EXPECT_THROW(DataDir(), InputError);  // no scenes/sweeps/default.json there
  fs::create_directories(d / "scenes/sweeps");
  WriteFileAtomic((d / "scenes/sweeps/default.json").string(), "{}\n");
  EXPECT_EQ(DataDir(), d.string());
  ::unsetenv("STEPOVER_DATA_DIR");
}

}  // namespace environment_test
}  // namespace
}  // namespace stepover
