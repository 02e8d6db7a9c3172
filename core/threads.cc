#include "core/threads.h"

#include <thread>

#include <oneapi/tbb/global_control.h>

namespace stepover {

ThreadLimit::ThreadLimit(int threads) {
  threads_ = threads > 0 ? threads : static_cast<int>(std::thread::hardware_concurrency());
  if (threads_ <= 0) threads_ = 1;
  control_ = std::make_shared<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads_);
}

ThreadLimit::~ThreadLimit() = default;

int CurrentThreadCount() {
  return static_cast<int>(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
}

}  // namespace stepover
