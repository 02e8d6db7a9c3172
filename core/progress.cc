#include "core/progress.h"

#include <cstdio>
#include <cstdlib>

#include <unistd.h>

namespace stepover {
namespace {
std::atomic<int> g_enabled{-1};  // -1: decide from the environment
bool Enabled() {
  int e = g_enabled.load();
  if (e < 0) {
    const char* env = std::getenv("STEPOVER_PROGRESS");
    e = env ? (env[0] == '1') : 1;
  }
  return e == 1;
}
}  // namespace

void Progress::SetGloballyEnabled(bool enabled) { g_enabled = enabled ? 1 : 0; }

Progress::Progress(std::string label, long total, std::string unit)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total) {
  start_ = last_print_ = std::chrono::steady_clock::now();
  tty_ = ::isatty(2);
}

Progress::~Progress() { Finish(); }

void Progress::Add(long n) {
  done_ += n;
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_print_).count();
  if (since < (tty_ ? 0.2 : 2.0)) return;
  std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
  if (!lock.owns_lock() || finished_) return;
  last_print_ = now;
  Print(false);
}

void Progress::Finish() {
  std::lock_guard<std::mutex> lock(mu_);
  if (finished_) return;
  finished_ = true;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (elapsed > 0.5) Print(true);  // only long work leaves a line behind
}

void Progress::Print(bool final_line) {
  if (!Enabled()) return;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const long done = done_.load();
  const double rate = elapsed > 0 ? done / elapsed : 0.0;
  const double left = rate > 0 ? (total_ - done) / rate : 0.0;
  const double pct = total_ > 0 ? 100.0 * done / total_ : 100.0;
  std::fprintf(stderr, "%s%s: %ld/%ld %s (%.0f%%) %.1f/s, %s %.0fs%s", tty_ ? "\r" : "", label_.c_str(), done,
               total_, unit_.c_str(), pct, rate, final_line ? "took" : "left", final_line ? elapsed : left,
               (final_line || !tty_) ? "\n" : "   ");
  std::fflush(stderr);
}

}  // namespace stepover
