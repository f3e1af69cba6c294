#include "pipeline/track/track_association.h"

#include <algorithm>

#include "pipeline/assoc/hungarian.h"

namespace pomona {

std::vector<TrackMatch> AssignTrackIds(const ClusterCloud& b, const std::vector<HistoryCapture>& history,
                                       const std::vector<Association>& associations, double min_score) {
  std::vector<int> masks;
  for (const auto& f : b.fruitlets)
    if (!f.points.empty()) masks.push_back(f.id);
  std::sort(masks.begin(), masks.end());
  std::vector<TrackMatch> out(masks.size());
  for (size_t i = 0; i < masks.size(); ++i) out[i].mask = masks[i];

  // Votes per (row = B's fruitlet, persistent id).
  std::vector<int64_t> ids;
  std::map<std::pair<size_t, int64_t>, std::pair<double, int>> votes;
  for (size_t h = 0; h < history.size() && h < associations.size(); ++h)
    for (const Match& m : associations[h].matches) {
      auto f = history[h].fruitlet_of.find(m.a);
      auto row = std::lower_bound(masks.begin(), masks.end(), m.b);
      if (f == history[h].fruitlet_of.end() || row == masks.end() || *row != m.b) continue;
      auto& v = votes[{size_t(row - masks.begin()), f->second}];
      v.first += m.score;
      ++v.second;
      ids.push_back(f->second);
    }
  for (auto it = votes.begin(); it != votes.end();) it = it->second.first < min_score ? votes.erase(it) : std::next(it);
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  if (ids.empty() || masks.empty()) return out;

  // Maximum total vote = minimum cost (-vote); a pair without votes costs 0 and is dropped.
  std::vector<std::vector<double>> cost(masks.size(), std::vector<double>(ids.size(), 0.0));
  for (const auto& [key, v] : votes) {
    const size_t col = size_t(std::lower_bound(ids.begin(), ids.end(), key.second) - ids.begin());
    cost[key.first][col] = -v.first;
  }
  const std::vector<int> assign = HungarianAssign(cost);
  for (size_t r = 0; r < masks.size(); ++r) {
    if (assign[r] < 0) continue;
    auto v = votes.find({r, ids[size_t(assign[r])]});
    if (v == votes.end()) continue;
    out[r].fruitlet = ids[size_t(assign[r])];
    out[r].score = float(v->second.first);
    out[r].votes = v->second.second;
  }
  return out;
}

Result<std::vector<TrackMatch>> AssociateWithTrack(const ClusterCloud& b, const std::vector<HistoryCapture>& history,
                                                   Associator& associator, double min_score) {
  std::vector<CloudPair> pairs;
  for (const auto& h : history) pairs.push_back({h.cloud, &b});
  std::vector<Association> assoc;
  if (!pairs.empty()) {
    POMONA_ASSIGN(assoc, associator.Run(pairs));
  }
  if (assoc.size() != pairs.size())
    return Fail("associator returned " + std::to_string(assoc.size()) + " results for " + std::to_string(pairs.size()) + " pairs");
  return AssignTrackIds(b, history, assoc, min_score);
}

}  // namespace pomona
