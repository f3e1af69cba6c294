#include "pipeline/assoc/batch_plan.h"

#include <algorithm>
#include <map>
#include <string>

namespace pomona {

std::vector<std::pair<size_t, size_t>> Batches(const std::vector<Pair>& pairs, size_t batch) {
  std::map<std::string, std::string> parent;
  auto root = [&](const std::string& c) {
    std::string r = c;
    for (auto it = parent.find(r); it != parent.end() && it->second != r; it = parent.find(r)) r = it->second;
    for (std::string x = c; x != r;) x = std::exchange(parent[x], r);  // path compression
    return r;
  };
  for (const auto& p : pairs) {
    const std::string ra = root(p.a), rb = root(p.b);
    if (ra != rb) parent[ra] = rb;
  }
  std::vector<std::pair<size_t, size_t>> jobs;
  for (size_t b0 = 0; b0 < pairs.size();) {
    size_t b1 = std::min(pairs.size(), b0 + batch);
    while (b1 < pairs.size() && b1 < b0 + batch + batch / 2 && root(pairs[b1].a) == root(pairs[b1 - 1].a)) ++b1;
    jobs.emplace_back(b0, b1);
    b0 = b1;
  }
  return jobs;
}

}  // namespace pomona
