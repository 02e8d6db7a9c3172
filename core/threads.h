#pragma once
// --threads N: caps TBB's worker count for the life of the object (0 = all cores).
#include <memory>

namespace stepover {

class ThreadLimit {
 public:
  explicit ThreadLimit(int threads);
  ~ThreadLimit();
  int threads() const { return threads_; }

 private:
  int threads_;
  std::shared_ptr<void> control_;
};

// The number of threads TBB will use right now.
int CurrentThreadCount();

}  // namespace stepover
