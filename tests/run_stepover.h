#pragma once
// Runs the `stepover` binary under test (STEPOVER_BINARY, set by stepover_add_test)
// through the shell: what it printed on stdout (and stderr, when asked) and its exit code.
#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace stepover::test_util {

enum class Stderr { kDiscard, kCapture };

inline std::string RunStepover(const std::string& args, int* rc, Stderr err = Stderr::kDiscard) {
  const std::string cmd =
      std::string(STEPOVER_BINARY) + " " + args + (err == Stderr::kCapture ? " 2>&1" : " 2>/dev/null");
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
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

}  // namespace stepover::test_util
