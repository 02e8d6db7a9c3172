// Order statistics (core/stats.h): each convention on small sets whose answer is
// known by hand, so that a caller switching conventions would fail here first.
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "core/stats.h"

namespace stepover {
namespace {
namespace stats_test {

TEST(Stats, UpperMedianIsAnElement) {
  EXPECT_DOUBLE_EQ(UpperMedian(std::vector<double>{5, 1, 3}), 3);
  EXPECT_DOUBLE_EQ(UpperMedian(std::vector<double>{4, 1, 3, 2}), 3);  // the upper of 2, 3
  EXPECT_DOUBLE_EQ(UpperMedian(std::vector<double>{}, -1.0), -1);
  std::vector<float> f = {2.5f, -1.0f, 7.0f, 0.5f, 3.0f};
  EXPECT_FLOAT_EQ(UpperMedianInPlace(&f), 2.5f);
  EXPECT_EQ(f.size(), 5u);
}

TEST(Stats, MedianAveragesAnEvenCount) {
  EXPECT_DOUBLE_EQ(Median({5, 1, 3}), 3);
  EXPECT_DOUBLE_EQ(Median({4, 1, 3, 2}), 2.5);
  EXPECT_DOUBLE_EQ(Median({7}), 7);
  EXPECT_DOUBLE_EQ(Median({10, -10}), 0);
}

TEST(Stats, NthSmallest) {
  std::vector<double> v = {9, 8, 7, 6, 5, 4, 3, 2, 1, 0};
  EXPECT_DOUBLE_EQ(NthSmallestInPlace(&v, 0), 0);
  EXPECT_DOUBLE_EQ(NthSmallestInPlace(&v, 9), 9);
  EXPECT_DOUBLE_EQ(NthSmallestInPlace(&v, 98 * v.size() / 100), 9);  // floor(0.98 n) = 9
}

TEST(Stats, QuantileNearestRoundsTheIndex) {
  std::vector<double> v;
  for (int i = 0; i <= 100; ++i) v.push_back(100 - i);  // 0..100, reversed
  EXPECT_DOUBLE_EQ(QuantileNearest(v, 0.0), 0);
  EXPECT_DOUBLE_EQ(QuantileNearest(v, 1.0), 100);
  EXPECT_DOUBLE_EQ(QuantileNearest(v, 0.98), 98);
  EXPECT_DOUBLE_EQ(QuantileNearest(v, 0.255), 26);  // index 25.5 rounds up
  EXPECT_DOUBLE_EQ(QuantileNearest({}, 0.5), 0);
  EXPECT_DOUBLE_EQ(QuantileNearest({}, 0.5, -2), -2);
  // The median of an even count is the upper middle element, as UpperMedian's.
  EXPECT_DOUBLE_EQ(QuantileNearest({4, 1, 3, 2}, 0.5), 3);
  std::vector<double> w = {3, 1, 2};
  EXPECT_DOUBLE_EQ(QuantileNearestInPlace(&w, 0.5), 2);
  EXPECT_DOUBLE_EQ(QuantileNearestInPlace(&w, 0.99), 3);  // reordered input, same answers
}

TEST(Stats, QuantileNearestRankOfSorted) {
  const std::vector<float> s = {0.0f, 0.2f, 1.5f, 3.0f, 5.0f};
  EXPECT_DOUBLE_EQ(QuantileNearestRank(s, 0.5), 1.5f);   // ceil(2.5) = 3rd
  EXPECT_DOUBLE_EQ(QuantileNearestRank(s, 0.9), 5.0f);   // ceil(4.5) = 5th
  EXPECT_DOUBLE_EQ(QuantileNearestRank(s, 0.2), 0.0f);   // ceil(1.0) = 1st
  EXPECT_DOUBLE_EQ(QuantileNearestRank(s, 0.21), 0.2f);  // ceil(1.05) = 2nd
  EXPECT_TRUE(std::isnan(QuantileNearestRank(std::vector<float>{}, 0.5)));
}

TEST(Stats, PercentileInterpolates) {
  EXPECT_TRUE(std::isnan(Percentile({}, 95)));
  EXPECT_DOUBLE_EQ(Percentile({3}, 95), 3);
  EXPECT_DOUBLE_EQ(Percentile({4, 1, 3, 2}, 50), 2.5);
  EXPECT_DOUBLE_EQ(Percentile({0, 10}, 95), 9.5);
}

// TrackedQuantile gives QuantileNearest's value on every array of a rotating point set
// (the footprint search's use: 0.5 deg steps, the margin it sets), at both ends, with
// ties, and across a jump larger than the margin (where it selects over every value).
TEST(Stats, TrackedQuantileIsQuantileNearestOfEachArray) {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 0.05);
  const size_t n = 997;
  std::vector<double> x(n), y(n);
  for (size_t i = 0; i < n; ++i) x[i] = 0.6 + g(rng), y[i] = 0.3 * g(rng);
  for (size_t i = 0; i < 40; ++i) x[i + 40] = x[i], y[i + 40] = y[i];  // ties
  const double step = 0.5 * 3.14159265358979 / 180;
  for (const double q : {0.0, 0.01, 0.1, 0.5, 0.9, 0.99, 1.0}) {
    const bool upper = q > 0.5;
    TrackedQuantile tracked(n, q, upper, 1.05 * step * 0.9);  // every point lies within 0.9 m
    std::vector<double> u(n);
    for (int k = 0; k < 400; ++k) {
      const double th = (k == 200 ? 60 : 1) * step * k;  // one jump of far more than a step
      for (size_t i = 0; i < n; ++i) u[i] = std::cos(th) * x[i] + std::sin(th) * y[i];
      ASSERT_EQ(tracked.Next(u), QuantileNearest(u, q)) << "q " << q << " step " << k;
    }
  }
  TrackedQuantile one(1, 0.99, true, 0.0);  // a single value, and a margin of 0
  EXPECT_EQ(one.Next({2.0}), 2.0);
  EXPECT_EQ(one.Next({3.0}), 3.0);
}

}  // namespace stats_test
}  // namespace
}  // namespace stepover
