#include "pipeline/track/store_tracks.h"

#include <algorithm>
#include <filesystem>
#include <map>

namespace pomona {

Result<StoredSeason> ReadSeason(SeasonStore& store) {
  StoredSeason s;
  POMONA_ASSIGN(auto clusters, store.Clusters());
  POMONA_ASSIGN(auto caps, store.Captures());
  std::vector<std::vector<StoredObservation>> obs(caps.size());
  s.clouds.resize(caps.size());
  for (size_t i = 0; i < caps.size(); ++i) {
    POMONA_ASSIGN(obs[i], store.Observations(caps[i].id, /*with_points=*/true));
    ClusterCloud& cc = s.clouds[i];
    cc.source = caps[i].name;
    cc.offset = caps[i].offset;
    cc.tag_id = caps[i].tag_id;
    for (auto& o : obs[i]) cc.fruitlets.push_back({o.mask, std::move(o.points)});
  }
  std::map<int64_t, size_t> cluster_index;
  for (const auto& k : clusters) {
    cluster_index[k.id] = s.clusters.size();
    ClusterSeries cs;
    cs.cluster = k.cluster_id;
    cs.tag_id = k.tag_id;
    cs.source = k.tag_source == "detected" ? TagSource::kDetected
                : k.tag_source == "capture.json" ? TagSource::kCaptureJson : TagSource::kClusterId;
    s.clusters.push_back(cs);
  }
  s.tracks.resize(s.clusters.size());
  std::vector<std::map<std::string, std::vector<size_t>>> by_date(s.clusters.size());
  for (size_t i = 0; i < caps.size(); ++i) {
    auto it = cluster_index.find(caps[i].cluster);
    if (it == cluster_index.end()) return Fail(store.path() + ": capture " + caps[i].name + " names a missing cluster");
    s.captures.push_back({caps[i].name, s.clusters[it->second].cluster, std::nullopt, caps[i].date, &s.clouds[i]});
    by_date[it->second][caps[i].date].push_back(i);
  }
  // Per date the primary shot is the one with the most clouds (ties: first by name), as GroupClusters.
  std::vector<std::map<size_t, std::pair<int, bool>>> where(s.clusters.size());  // capture -> (date, primary)
  for (size_t k = 0; k < s.clusters.size(); ++k)
    for (auto& [date, idx] : by_date[k]) {
      std::stable_sort(idx.begin(), idx.end(), [&](size_t a, size_t b) {
        const size_t na = s.clouds[a].WithCloud(), nb = s.clouds[b].WithCloud();
        return na != nb ? na > nb : caps[a].name < caps[b].name;
      });
      for (size_t j = 0; j < idx.size(); ++j) where[k][idx[j]] = {int(s.clusters[k].dates.size()), j == 0};
      s.clusters[k].dates.push_back(date);
      s.clusters[k].shots.push_back(idx);
    }
  for (size_t i = 0; i < caps.size(); ++i) {
    const size_t k = cluster_index[caps[i].cluster];
    const auto [date, primary] = where[k][i];
    for (const auto& o : obs[i]) {
      if (o.fruitlet <= 0 || o.number <= 0) continue;
      if (o.score != 0) s.scores[{i, o.mask}] = o.score;
      auto& t = s.tracks[k];
      if (t.size() < size_t(o.number)) t.resize(size_t(o.number));
      t[size_t(o.number) - 1].points.push_back({date, i, o.mask, primary});
    }
  }
  for (auto& ts : s.tracks)
    for (auto& t : ts)
      std::stable_sort(t.points.begin(), t.points.end(), [](const TrackPoint& a, const TrackPoint& b) {
        return a.date != b.date ? a.date < b.date : a.primary > b.primary;
      });
  return s;
}

Result<StoredSeason> ReadSeason(const std::string& path) {
  if (!std::filesystem::exists(path)) return Fail(path + ": no such season store");
  POMONA_ASSIGN(auto store, SeasonStore::Open(path));
  return ReadSeason(*store);
}

}  // namespace pomona
