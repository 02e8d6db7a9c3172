#pragma once
// Order statistics: one function per convention, named for it, so that a caller's
// choice (which element of an even count is "the median", how a quantile rounds) is
// visible at the call and written once.
//   UpperMedian         sorted[n / 2]: an element of the set, the upper one of an even count
//   Median              the mean of the two middle elements of an even count
//   QuantileNearest     sorted[round(q (n - 1))]; TrackedQuantile the same over a sequence
//                       of arrays that change little from one to the next
//   QuantileNearestRank sorted[ceil(q n) - 1] (Middlebury's A50 .. A99)
//   Percentile          linear interpolation between closest ranks (NumPy's default)
// The *InPlace forms partially reorder their input (std::nth_element) and need n >= 1.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

namespace stepover {

// The k-th smallest value (0-based) of `*values`, which are partially reordered.
template <typename T>
T NthSmallestInPlace(std::vector<T>* values, size_t k) {
  std::nth_element(values->begin(), values->begin() + k, values->end());
  return (*values)[k];
}

// sorted[n / 2].
template <typename T>
T UpperMedianInPlace(std::vector<T>* values) {
  return NthSmallestInPlace(values, values->size() / 2);
}
// sorted[n / 2], or `if_empty`.
template <typename T>
T UpperMedian(std::vector<T> values, T if_empty = T(0)) {
  return values.empty() ? if_empty : UpperMedianInPlace(&values);
}

// The middle element, or the mean of the two middle ones of an even count (n >= 1).
inline double Median(std::vector<double> values) {
  double m = UpperMedianInPlace(&values);
  const size_t half = values.size() / 2;
  if (values.size() % 2 == 0) m = 0.5 * (m + *std::max_element(values.begin(), values.begin() + half));
  return m;
}

// sorted[round(q (n - 1))], q in [0, 1].
template <typename T>
T QuantileNearestInPlace(std::vector<T>* values, double q) {
  const size_t n = values->size();
  return NthSmallestInPlace(values, std::min(n - 1, static_cast<size_t>(q * (n - 1) + 0.5)));
}

// The same on a copy, or `if_empty`.
inline double QuantileNearest(std::vector<double> values, double q, double if_empty = 0) {
  return values.empty() ? if_empty : QuantileNearestInPlace(&values, q);
}

// QuantileNearestInPlace(values, q) of a sequence of arrays whose values change a little
// from one to the next, exactly and without selecting over every value each time: the
// result is the rank-k order statistic, k = round(q (n - 1)); the values at most `margin`
// beyond the last result (below it for a lower end, above for an upper one) hold it
// whenever there are enough of them (for a lower end, more than k; all the others lie
// beyond them), and only those are selected from. Where there are too few (the first
// array, or a jump larger than the margin) every value is. Every array has the same
// n >= 1 values; `upper`: q is near 1 (the candidates lie above the last result).
class TrackedQuantile {
 public:
  TrackedQuantile(size_t n, double q, bool upper, double margin)
      : n_(n), k_(std::min(n - 1, static_cast<size_t>(q * (n - 1) + 0.5))), upper_(upper), margin_(margin) {}
  double Next(const std::vector<double>& values) {
    Start();
    for (const double x : values) Offer(x);
    return Result(values);
  }
  // The same in three steps, so that a caller can offer the values as it computes them
  // (several trackers in one pass): Start, Offer every value of the array in order, then
  // Result with the whole array (which it reads only where the candidates are too few).
  void Start() {
    c_.resize(n_);
    m_ = 0;
    t_ = upper_ ? last_ - margin_ : last_ + margin_;
  }
  // The candidates are written to the front of c_ (every value is written, the count
  // advanced over those beyond t: no branch).
  void Offer(double x) {
    c_[m_] = x;
    m_ += upper_ ? x >= t_ : x <= t_;
  }
  double Result(const std::vector<double>& values) {
    if (have_) {
      // Lower end: the rank-k value is the rank-k of the candidates when they are more
      // than k. Upper end: it is rank k - (n - m) among them when that is not negative.
      if (!upper_ && m_ > k_) return Keep(NthOf(m_, k_));
      if (upper_ && m_ + k_ >= n_) return Keep(NthOf(m_, k_ + m_ - n_));
    }
    c_.assign(values.begin(), values.end());
    have_ = true;
    return Keep(NthOf(c_.size(), k_));
  }

 private:
  double Keep(double x) { return last_ = x; }
  // The k-th smallest of c_'s first m values (which are partially reordered).
  double NthOf(size_t m, size_t k) {
    std::nth_element(c_.begin(), c_.begin() + k, c_.begin() + m);
    return c_[k];
  }
  size_t n_, k_;
  bool upper_;
  double margin_;
  bool have_ = false;
  double last_ = 0, t_ = 0;
  size_t m_ = 0;
  std::vector<double> c_;
};

// sorted[ceil(q n) - 1] (the nearest-rank definition), q in (0, 1], of values already
// sorted ascending; NaN for none.
template <typename T>
double QuantileNearestRank(const std::vector<T>& sorted, double q) {
  if (sorted.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t k = static_cast<size_t>(std::ceil(q * sorted.size()));
  return sorted[std::min(sorted.size() - 1, k == 0 ? 0 : k - 1)];
}

// The `pct` percentile (0..100) with linear interpolation between the closest ranks;
// NaN for none.
inline double Percentile(std::vector<double> values, double pct) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const double pos = pct / 100.0 * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(values.size() - 1, lo + 1);
  return values[lo] + (values[hi] - values[lo]) * (pos - static_cast<double>(lo));
}

}  // namespace stepover
