// --threads N (core/threads.h): TBB and OpenCV both follow N while a ThreadLimit lives;
// N = 0 (the default) leaves OpenCV's threading as it is (cv::setNumThreads(0) would
// turn it off).
#include <gtest/gtest.h>
#include <opencv2/core/utility.hpp>

#include "core/threads.h"

namespace stepover {
namespace {
namespace threads_test {

TEST(ThreadLimit, OpenCvFollowsAPositiveCountAndKeepsItsDefaultForZero) {
  const int before = cv::getNumThreads();
  ASSERT_GE(before, 1);
  {
    const ThreadLimit all(0);
    EXPECT_EQ(cv::getNumThreads(), before);
    EXPECT_GE(CurrentThreadCount(), 1);
  }
  {
    const ThreadLimit one(1);
    EXPECT_EQ(cv::getNumThreads(), 1);
    EXPECT_EQ(CurrentThreadCount(), 1);
  }
  EXPECT_EQ(cv::getNumThreads(), before);
}

}  // namespace threads_test
}  // namespace
}  // namespace stepover
