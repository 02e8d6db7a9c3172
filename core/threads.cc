#include "core/threads.h"

#include <thread>

#include <oneapi/tbb/global_control.h>
#include <opencv2/core/utility.hpp>

namespace stepover {

ThreadLimit::ThreadLimit(int threads) {
  threads_ = threads > 0 ? threads : static_cast<int>(std::thread::hardware_concurrency());
  if (threads_ <= 0) threads_ = 1;
  control_ = std::make_shared<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads_);
  if (threads > 0) {
    opencv_before_ = cv::getNumThreads();
    cv::setNumThreads(threads);
  }
}

ThreadLimit::~ThreadLimit() {
  if (opencv_before_ >= 0) cv::setNumThreads(opencv_before_);
}

int CurrentThreadCount() {
  return static_cast<int>(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
}

}  // namespace stepover
