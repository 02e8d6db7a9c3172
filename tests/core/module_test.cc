// The lazily loaded modules (core/module.h): where they are looked for, what a missing
// one says, and which commands run without any (the program's start-up holds neither
// PCL nor OpenCV's imgcodecs: rendering, datasets and the paper's method need no module).
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "core/module.h"
#include "tests/run_stepover.h"

namespace stepover {
namespace {
namespace module_test {
namespace fs = std::filesystem;

std::string Tmp(const std::string& name) {
  const char* t = std::getenv("STEPOVER_TEST_TMP");
  const fs::path p = fs::path(t ? t : "/tmp") / "core_module" / name;
  fs::create_directories(p);
  return p.string();
}

// STEPOVER_MODULE_DIR set for the scope, the previous value (or none) restored after.
class ModuleDir {
 public:
  explicit ModuleDir(const std::string& dir) {
    if (const char* old = std::getenv("STEPOVER_MODULE_DIR")) old_ = old;
    ::setenv("STEPOVER_MODULE_DIR", dir.c_str(), 1);
  }
  ~ModuleDir() {
    if (old_) ::setenv("STEPOVER_MODULE_DIR", old_->c_str(), 1);
    else ::unsetenv("STEPOVER_MODULE_DIR");
  }

 private:
  std::optional<std::string> old_;
};

// The folder the program under test was built in, which holds its modules.
std::string ProgramDir() { return fs::path(STEPOVER_BINARY).parent_path().string(); }

std::string MessageOf(const std::string& file, const char* symbol) {
  try {
    LoadModuleApi(file, symbol);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(Module, AMissingModuleNamesWhereItLookedAndTheVariable) {
  const std::string dir = Tmp("empty");
  const ModuleDir env(dir);
  const std::string msg = MessageOf("stepover-none.so", "stepover_none_api");
  EXPECT_NE(msg.find("stepover-none.so was not found"), std::string::npos) << msg;
  EXPECT_NE(msg.find((fs::path(dir) / "stepover-none.so").string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("STEPOVER_MODULE_DIR"), std::string::npos) << msg;
}

TEST(Module, TheBuiltModulesLoadOnceAndExportTheirTables) {
  const ModuleDir env(ProgramDir());
  for (const auto& [file, symbol] : {std::pair<const char*, const char*>{"stepover-pcl.so", "stepover_robust_pcl_api"},
                                     {"stepover-opencv.so", "stepover_opencv_io_api"}}) {
    SCOPED_TRACE(file);
    const void* a = LoadModuleApi(file, symbol);
    ASSERT_NE(a, nullptr);
    EXPECT_EQ(LoadModuleApi(file, symbol), a);  // resolved once, the same table after
  }
}

TEST(Module, AModuleWithoutTheFunctionSaysSo) {
  const ModuleDir env(ProgramDir());
  const std::string msg = MessageOf("stepover-pcl.so", "stepover_no_such_api");
  EXPECT_NE(msg.find("has no function stepover_no_such_api"), std::string::npos) << msg;
}

// Without any module: a render and the paper's measure run; the robust measure, which
// needs stepover-pcl.so, fails with exit 2 and says which module is missing.
TEST(Module, CommandsThatNeedNoModuleRunWithoutAny) {
  const std::string dir = Tmp("pair");
  const ModuleDir env(Tmp("none"));  // inherited by the program run below
  using test_util::RunStepover;
  int rc = -1;
  std::string out = RunStepover("render " + std::string(STEPOVER_SOURCE_DIR) + "/scenes/paper_box.json --out " + dir,
                                &rc, test_util::Stderr::kCapture);
  ASSERT_EQ(rc, 0) << out;
  out = RunStepover("measure " + dir + " --method paper --quiet --out " + dir + "/paper.json", &rc,
                    test_util::Stderr::kCapture);
  EXPECT_EQ(rc, 0) << out;
  out = RunStepover("measure " + dir + " --method robust --quiet --out " + dir + "/robust.json", &rc,
                    test_util::Stderr::kCapture);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("stepover-pcl.so was not found"), std::string::npos) << out;
}

}  // namespace module_test
}  // namespace
}  // namespace stepover
