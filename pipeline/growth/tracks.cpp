#include "pipeline/growth/tracks.h"

#include <algorithm>
#include <map>
#include <set>
#include <tuple>

#include "pomona/capture.h"

namespace pomona {
namespace {

bool HasCloud(const ClusterCloud& c, int id) {
  for (const auto& f : c.fruitlets)
    if (f.id == id) return !f.points.empty();
  return false;
}

}  // namespace

const char* ToString(TagSource s) {
  return s == TagSource::kDetected ? "detected" : s == TagSource::kCaptureJson ? "capture.json" : "cluster_id";
}

ClusterTag ClusterTagOf(int detected, std::optional<int> json_tag_id) {
  if (detected >= 0) return {detected, TagSource::kDetected};
  if (json_tag_id) return {*json_tag_id, TagSource::kCaptureJson};
  return {-1, TagSource::kClusterId};
}

Result<std::vector<ClusterSeries>> GroupClusters(const std::vector<GrowthCapture>& caps, std::vector<std::string>* notes) {
  // Key: (0, tag) for a tag, (1, cluster_id) without one.
  std::map<std::pair<int, std::string>, ClusterSeries> groups;
  std::map<std::pair<int, std::string>, std::map<std::string, std::vector<size_t>>> by_date;
  for (size_t i = 0; i < caps.size(); ++i) {
    const GrowthCapture& c = caps[i];
    if (!IsValidDate(c.date)) return Fail(c.name + "/capture.json: bad date '" + c.date + "'");
    if (!c.cloud) return Fail(c.name + ": no fruitlet clouds");
    const auto [tag, src] = ClusterTagOf(c.cloud->tag_id, c.json_tag_id);
    if (src == TagSource::kCaptureJson) {
      if (notes) notes->push_back(c.name + ": no AprilTag detected; using capture.json tag_id " + std::to_string(tag));
    } else if (src == TagSource::kClusterId) {
      if (notes) notes->push_back(c.name + ": no AprilTag detected and no tag_id in capture.json; grouped by cluster_id '" +
                                  c.cluster_id + "'");
    } else if (c.json_tag_id && *c.json_tag_id != tag && notes) {
      notes->push_back(c.name + ": detected AprilTag " + std::to_string(tag) + " differs from capture.json tag_id " +
                       std::to_string(*c.json_tag_id) + "; using the detected tag");
    }
    const auto key = tag >= 0 ? std::make_pair(0, std::to_string(1000000000 + tag)) : std::make_pair(1, c.cluster_id);
    ClusterSeries& g = groups[key];
    if (by_date[key].empty()) {
      g.cluster = c.cluster_id;
      g.tag_id = tag;
      g.source = src;
    }
    g.source = std::max(g.source, src);
    by_date[key][c.date].push_back(i);
  }
  std::vector<ClusterSeries> out;
  for (auto& [key, g] : groups) {
    for (auto& [date, idx] : by_date[key]) {
      // Primary: the shot with the most clouds (ties: first by name).
      std::stable_sort(idx.begin(), idx.end(), [&](size_t a, size_t b) {
        const size_t na = caps[a].cloud->WithCloud(), nb = caps[b].cloud->WithCloud();
        return na != nb ? na > nb : caps[a].name < caps[b].name;
      });
      g.dates.push_back(date);
      g.shots.push_back(idx);
    }
    out.push_back(std::move(g));
  }
  return out;
}

std::vector<Link> PlanLinks(const ClusterSeries& s) {
  std::vector<Link> links;
  const int n = static_cast<int>(s.dates.size());
  for (int d = 0; d < n; ++d) {
    for (size_t k = 1; k < s.shots[d].size(); ++k) links.push_back({s.shots[d][0], s.shots[d][k], d, d, LinkKind::kSameDate});
    if (d + 1 < n) links.push_back({s.shots[d][0], s.shots[d + 1][0], d, d + 1, LinkKind::kNext});
    if (d + 2 < n) links.push_back({s.shots[d][0], s.shots[d + 2][0], d, d + 2, LinkKind::kSkip});
  }
  return links;
}

std::vector<Track> BuildTracks(const ClusterSeries& s, const std::vector<GrowthCapture>& caps,
                               const std::vector<Link>& links, const std::vector<Association>& assoc) {
  std::vector<Track> tracks;
  std::map<std::pair<int, int>, size_t> track_of;  // (date, primary detection) -> track
  auto last_date = [&](size_t t) { return tracks[t].points.back().date; };
  const int n = static_cast<int>(s.dates.size());
  for (int d = 0; d < n; ++d) {
    const size_t prim = s.shots[d][0];
    const ClusterCloud& cloud = *caps[prim].cloud;
    auto extend = [&](const Link& l, const Association& r, bool skip) {
      for (const Match& m : r.matches) {
        auto it = track_of.find({l.date_a, m.a});
        if (it == track_of.end() || track_of.count({d, m.b}) || !HasCloud(cloud, m.b)) continue;
        if (last_date(it->second) != l.date_a) continue;  // already continued elsewhere
        if (skip && last_date(it->second) != d - 2) continue;
        tracks[it->second].points.push_back({d, prim, m.b, true});
        track_of[{d, m.b}] = it->second;
      }
    };
    for (size_t i = 0; i < links.size(); ++i)
      if (links[i].kind == LinkKind::kNext && links[i].date_b == d && links[i].b == prim) extend(links[i], assoc[i], false);
    for (size_t i = 0; i < links.size(); ++i)
      if (links[i].kind == LinkKind::kSkip && links[i].date_b == d && links[i].b == prim) extend(links[i], assoc[i], true);
    for (const auto& f : cloud.fruitlets) {
      if (f.points.empty() || track_of.count({d, f.id})) continue;
      track_of[{d, f.id}] = tracks.size();
      tracks.push_back({{{d, prim, f.id, true}}});
    }
    // Secondary shots of this date.
    for (size_t i = 0; i < links.size(); ++i) {
      const Link& l = links[i];
      if (l.kind != LinkKind::kSameDate || l.date_a != d) continue;
      for (const Match& m : assoc[i].matches) {
        auto it = track_of.find({d, m.a});
        if (it == track_of.end() || !HasCloud(*caps[l.b].cloud, m.b)) continue;
        tracks[it->second].points.push_back({d, l.b, m.b, false});
      }
    }
  }
  return tracks;
}

}  // namespace pomona
