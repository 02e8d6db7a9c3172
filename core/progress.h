#pragma once
// Progress of long work on stderr: "label: done/total (pct) rate/s, ETA". Thread
// safe; redraws at most a few times a second; stdout stays clean.
#include <atomic>
#include <chrono>
#include <mutex>
#include <string>

namespace stepover {

class Progress {
 public:
  // `enabled`: false silences it (tests, --quiet). Defaults to stderr being a TTY or
  // STEPOVER_PROGRESS=1; a non-TTY gets a line at most every 2 s.
  Progress(std::string label, long total, std::string unit = "items");
  ~Progress();
  void Add(long n = 1);
  void Finish();
  static void SetGloballyEnabled(bool enabled);

 private:
  void Print(bool final_line);
  std::string label_, unit_;
  long total_;
  std::atomic<long> done_{0};
  std::chrono::steady_clock::time_point start_, last_print_;
  std::mutex mu_;
  bool tty_ = false, finished_ = false;
};

}  // namespace stepover
