#include "pipeline/matcher/host_assignment.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "pipeline/assoc/hungarian.h"

namespace pomona {
namespace {

void Unmatch(PairMatches& r) {
  std::fill(r.m0.begin(), r.m0.end(), -1);
  std::fill(r.m1.begin(), r.m1.end(), -1);
  std::fill(r.scores0.begin(), r.scores0.end(), 0.f);
}

void Keep(PairMatches& r, size_t i, size_t j, float log_p, float threshold) {
  const float s = std::exp(log_p);
  if (s <= threshold) return;
  r.m0[i] = int32_t(j);
  r.m1[j] = int32_t(i);
  r.scores0[i] = s;
}

}  // namespace

void MutualMatches(PairMatches& r, uint64_t T, float threshold) {
  const size_t na = r.m0.size(), nb = r.m1.size();
  Unmatch(r);
  auto P = [&](size_t i, size_t j) { return r.log_assign[i * (T + 1) + j]; };
  std::vector<size_t> best_i(nb, 0);
  for (size_t j = 0; j < nb; ++j)
    for (size_t i = 1; i < na; ++i)
      if (P(i, j) > P(best_i[j], j)) best_i[j] = i;
  for (size_t i = 0; i < na && nb; ++i) {
    size_t j = 0;
    for (size_t k = 1; k < nb; ++k)
      if (P(i, k) > P(i, j)) j = k;
    if (best_i[j] == i) Keep(r, i, j, P(i, j), threshold);
  }
}

void OptimalMatches(PairMatches& r, uint64_t T, float threshold) {
  const size_t na = r.m0.size(), nb = r.m1.size();
  Unmatch(r);
  if (!na || !nb) return;
  std::vector<std::vector<double>> cost(na, std::vector<double>(nb));
  for (size_t i = 0; i < na; ++i)
    for (size_t j = 0; j < nb; ++j) cost[i][j] = -double(r.log_assign[i * (T + 1) + j]);
  const std::vector<int> col = HungarianAssign(cost);
  for (size_t i = 0; i < na; ++i)
    if (col[i] >= 0) Keep(r, i, size_t(col[i]), -float(cost[i][size_t(col[i])]), threshold);
}

}  // namespace pomona
