#include "pipeline/track/mot_metrics.h"

#include <algorithm>
#include <map>
#include <set>

#include "pipeline/assoc/hungarian.h"

namespace pomona {

MotSummary ScoreTracks(const std::vector<MotFrame>& frames) {
  MotSummary s;
  std::map<std::string, std::map<std::pair<int, int64_t>, long>> shared;  // cluster -> (truth, id) -> detections
  std::map<std::pair<std::string, int>, int64_t> last_id;                 // (cluster, truth) -> id at its last detection
  std::map<std::pair<std::string, int>, std::set<int64_t>> ids_of;
  std::set<std::pair<std::string, int64_t>> all_ids;
  for (const MotFrame& f : frames)
    for (const MotDetection& d : f.detections) {
      if (d.truth >= 0) ++s.truth;
      if (d.id > 0) {
        ++s.predicted;
        all_ids.insert({f.cluster, d.id});
      }
      if (d.truth < 0) {
        if (d.id > 0) ++s.false_ids;
        continue;
      }
      const auto key = std::make_pair(f.cluster, d.truth);
      ids_of[key];
      if (d.id <= 0) {
        ++s.misses;
        continue;
      }
      ++shared[f.cluster][{d.truth, d.id}];
      ids_of[key].insert(d.id);
      auto it = last_id.find(key);
      if (it != last_id.end() && it->second != d.id) ++s.id_switches;
      last_id[key] = d.id;
    }
  for (const auto& [key, ids] : ids_of)
    if (ids.size() > 1) s.fragments += static_cast<long>(ids.size()) - 1;
  s.true_fruitlets = static_cast<long>(ids_of.size());
  s.ids = static_cast<long>(all_ids.size());

  // IDTP: per cluster, the truth-to-id matching with the most shared detections.
  for (const auto& [cluster, counts] : shared) {
    std::vector<int> truths;
    std::vector<int64_t> ids;
    for (const auto& [k, n] : counts) {
      truths.push_back(k.first);
      ids.push_back(k.second);
    }
    std::sort(truths.begin(), truths.end());
    truths.erase(std::unique(truths.begin(), truths.end()), truths.end());
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    std::vector<std::vector<double>> cost(truths.size(), std::vector<double>(ids.size(), 0.0));
    for (const auto& [k, n] : counts)
      cost[size_t(std::lower_bound(truths.begin(), truths.end(), k.first) - truths.begin())]
          [size_t(std::lower_bound(ids.begin(), ids.end(), k.second) - ids.begin())] = -double(n);
    const std::vector<int> a = HungarianAssign(cost);
    for (size_t r = 0; r < truths.size(); ++r)
      if (a[r] >= 0) s.idtp += static_cast<long>(-cost[r][size_t(a[r])]);
  }
  s.idp = s.predicted ? double(s.idtp) / s.predicted : 1;
  s.idr = s.truth ? double(s.idtp) / s.truth : 1;
  s.idf1 = s.truth + s.predicted ? 2.0 * s.idtp / double(s.truth + s.predicted) : 1;
  s.mota = s.truth ? 1 - double(s.misses + s.false_ids + s.id_switches) / s.truth : 1;
  return s;
}

}  // namespace pomona
