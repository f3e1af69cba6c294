// The order statistics of the growth stage, one name per meaning (all 0 for an empty input).
#pragma once
#include <algorithm>
#include <cmath>
#include <vector>

namespace pomona {

// The middle element, the upper of the two for an even count (robust fits: no averaging).
inline double UpperMedian(std::vector<double> v) {
  if (v.empty()) return 0;
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  return v[m];
}

// numpy's median: the mean of the two middle elements for an even count (reported figures).
inline double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n == 0 ? 0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// numpy's default quantile: linear between the order statistics around q * (n - 1).
inline double InterpolatedQuantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double x = q * (v.size() - 1);
  const size_t i = static_cast<size_t>(x);
  const double f = x - i;
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v.back();
}

// The nearest-rank quantile: the smallest element with at least q of the values at or below it.
inline double NearestRankQuantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(std::ceil(q * v.size())) - (q > 0 ? 1 : 0))];
}

}  // namespace pomona
