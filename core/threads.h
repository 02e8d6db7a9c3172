#pragma once
// --threads N: caps TBB's worker count and OpenCV's threads for the life of the object
// (0 = all cores: OpenCV keeps its default, since cv::setNumThreads(0) would turn its
// threading off).
#include <memory>

namespace stepover {

class ThreadLimit {
 public:
  explicit ThreadLimit(int threads);
  ~ThreadLimit();
  ThreadLimit(const ThreadLimit&) = delete;
  ThreadLimit& operator=(const ThreadLimit&) = delete;
  int threads() const { return threads_; }

 private:
  int threads_;
  int opencv_before_ = -1;  // OpenCV's thread count to restore (-1: left alone)
  std::shared_ptr<void> control_;
};

// The number of threads TBB will use right now.
int CurrentThreadCount();

}  // namespace stepover
