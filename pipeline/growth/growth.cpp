#include "pipeline/growth/growth.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "pomona/capture.h"
#include "pipeline/growth/stats.h"

namespace pomona {
namespace {

const Fruitlet* FindFruitlet(const ClusterCloud& c, int id) {
  for (const auto& f : c.fruitlets)
    if (f.id == id) return &f;
  return nullptr;
}

}  // namespace

Result<GrowthReport> AnalyseGrowth(const std::vector<GrowthCapture>& caps, const std::vector<const Labels*>& labels,
                                   Associator& associator, const GrowthOptions& o) {
  GrowthReport rep;
  rep.captures = caps;
  POMONA_ASSIGN(rep.clusters, GroupClusters(caps, &rep.notes));

  // Every link of every cluster in one associator batch.
  std::vector<std::vector<Link>> links(rep.clusters.size());
  std::vector<CloudPair> pairs;
  for (size_t k = 0; k < rep.clusters.size(); ++k) {
    links[k] = PlanLinks(rep.clusters[k]);
    for (const Link& l : links[k]) pairs.push_back({caps[l.a].cloud, caps[l.b].cloud});
  }
  std::vector<Association> assoc;
  if (!pairs.empty()) {
    POMONA_ASSIGN(assoc, associator.Run(pairs));
  }
  if (assoc.size() != pairs.size()) return Fail("associator returned " + std::to_string(assoc.size()) + " results for " +
                                                std::to_string(pairs.size()) + " pairs");
  rep.associations = pairs.size();

  std::vector<std::vector<Track>> tracks(rep.clusters.size());
  size_t off = 0;
  for (size_t k = 0; k < rep.clusters.size(); ++k) {
    std::vector<Association> a(assoc.begin() + off, assoc.begin() + off + links[k].size());
    off += links[k].size();
    tracks[k] = BuildTracks(rep.clusters[k], caps, links[k], a);
    // Fruitlet numbering: by first date, then left to right in the image of that date.
    auto first_x = [&](const Track& t) {
      const ClusterCloud& cc = *caps[t.points[0].capture].cloud;
      const Fruitlet* f = FindFruitlet(cc, t.points[0].detection);
      return f ? f->Centroid().x() + cc.offset.x() : 0.f;
    };
    std::stable_sort(tracks[k].begin(), tracks[k].end(), [&](const Track& x, const Track& y) {
      if (x.points[0].date != y.points[0].date) return x.points[0].date < y.points[0].date;
      return first_x(x) < first_x(y);
    });
  }
  POMONA_ASSIGN(GrowthReport out, GrowthFromTracks(caps, labels, rep.clusters, tracks, o));
  out.notes.insert(out.notes.begin(), rep.notes.begin(), rep.notes.end());
  out.associations = rep.associations;
  return out;
}

Result<GrowthReport> GrowthFromTracks(const std::vector<GrowthCapture>& caps, const std::vector<const Labels*>& labels,
                                      const std::vector<ClusterSeries>& clusters,
                                      const std::vector<std::vector<Track>>& tracks, const GrowthOptions& o) {
  GrowthReport rep;
  rep.captures = caps;
  rep.clusters = clusters;
  if (tracks.size() != clusters.size()) return Fail("tracks for " + std::to_string(tracks.size()) + " of " +
                                                    std::to_string(clusters.size()) + " clusters");
  // Diameter of every detection that a track uses, once.
  std::map<std::pair<size_t, int>, DiameterEstimate> fits;
  auto fit = [&](size_t cap, int det) -> const DiameterEstimate& {
    auto it = fits.find({cap, det});
    if (it != fits.end()) return it->second;
    const ClusterCloud& cc = *caps[cap].cloud;
    const Fruitlet* f = FindFruitlet(cc, det);
    DiameterEstimate e = f ? FitDiameter(f->points, -cc.offset, o.diameter) : DiameterEstimate{};
    return fits.emplace(std::make_pair(cap, det), e).first->second;
  };

  for (size_t k = 0; k < rep.clusters.size(); ++k) {
    const ClusterSeries& s = rep.clusters[k];
    std::vector<double> day(s.dates.size());
    for (size_t d = 0; d < s.dates.size(); ++d) {
      POMONA_ASSIGN(day[d], DaysBetween(s.dates[0], s.dates[d]));
    }
    int number = 0;
    for (const Track& t : tracks[k]) {
      ++number;
      if (t.points.empty()) continue;
      FruitletRecord r;
      r.cluster = k;
      r.fruitlet = number;
      r.track = t;
      std::map<int, int> votes;
      for (const TrackPoint& p : t.points) {
        if (r.dates.empty() || r.dates.back().date != p.date) {
          FruitletDate fd;
          fd.date = p.date;
          fd.day = day[p.date];
          fd.capture = p.capture;
          fd.detection = p.detection;
          r.dates.push_back(fd);
        }
        FruitletDate& fd = r.dates.back();
        const DiameterEstimate& e = fit(p.capture, p.detection);
        if (e.ok) fd.shot_diameters_mm.push_back(e.diameter_mm);
        if (const Labels* L = labels[p.capture]) {
          const int fid = L->FruitletOf(p.detection);
          if (fid >= 0) ++votes[fid];
          if (p.primary && fid >= 0) {
            fd.truth_fruitlet = fid;
            if (const FruitletTruth* ft = L->Truth(fid)) fd.truth_diameter_mm = ft->diameter_mm;
          }
        }
      }
      std::vector<double> x, y;
      for (FruitletDate& fd : r.dates) {
        if (fd.shot_diameters_mm.empty()) continue;
        fd.diameter_mm = Median(fd.shot_diameters_mm);
        x.push_back(fd.day);
        y.push_back(*fd.diameter_mm);
      }
      r.rate_mm_per_day = GrowthRate(x, y);
      if (!votes.empty()) {
        r.truth_fruitlet = std::max_element(votes.begin(), votes.end(), [](auto& p, auto& q) { return p.second < q.second; })->first;
        for (const TrackPoint& p : t.points)
          if (labels[p.capture])
            if (const FruitletTruth* ft = labels[p.capture]->Truth(r.truth_fruitlet)) {
              r.truth_drops = ft->drops;
              break;
            }
      }
      rep.fruitlets.push_back(std::move(r));
    }
  }

  // Samples and the growth rate model.
  std::map<std::string, size_t> sample_of;
  for (size_t k = 0; k < rep.clusters.size(); ++k) {
    std::string key;
    if (o.sample == SampleBy::kAll) {
      key = "all";
    } else if (o.sample == SampleBy::kCluster) {
      key = rep.clusters[k].cluster + (rep.clusters[k].tag_id >= 0 ? " (tag " + std::to_string(rep.clusters[k].tag_id) + ")" : "");
    } else {
      for (const auto& d : rep.clusters[k].dates) key += (key.empty() ? "" : ",") + d;
    }
    auto it = sample_of.find(key);
    if (it == sample_of.end()) {
      it = sample_of.emplace(key, rep.samples.size()).first;
      rep.samples.push_back({key, {}, {}});
    }
    rep.samples[it->second].clusters.push_back(k);
  }
  for (size_t si = 0; si < rep.samples.size(); ++si) {
    SampleSummary& S = rep.samples[si];
    std::vector<size_t> members;
    std::vector<std::optional<double>> rates;
    for (size_t i = 0; i < rep.fruitlets.size(); ++i)
      if (std::count(S.clusters.begin(), S.clusters.end(), rep.fruitlets[i].cluster)) {
        members.push_back(i);
        rates.push_back(rep.fruitlets[i].rate_mm_per_day);
      }
    S.result = PredictFruitSet(rates, o.fruit_set);
    for (size_t j = 0; j < members.size(); ++j) {
      rep.fruitlets[members[j]].fate = S.result.fate[j];
      rep.fruitlets[members[j]].sample = si;
    }
    rep.rated += S.result.rated;
    rep.persist += S.result.persist;
  }
  rep.fruit_set = rep.rated ? static_cast<double>(rep.persist) / rep.rated : 0;

  // Truth.
  TruthCheck& T = rep.truth;
  T.available = std::any_of(labels.begin(), labels.end(), [](const Labels* l) { return l != nullptr; });
  if (T.available) {
    std::vector<double> err, abserr, shot_abserr;
    for (const FruitletRecord& r : rep.fruitlets)
      for (const FruitletDate& fd : r.dates) {
        if (fd.truth_diameter_mm <= 0) continue;
        if (fd.diameter_mm) {
          err.push_back(*fd.diameter_mm - fd.truth_diameter_mm);
          abserr.push_back(std::abs(err.back()));
        }
      }
    for (const FruitletRecord& r : rep.fruitlets)
      for (const TrackPoint& p : r.track.points) {
        const Labels* L = labels[p.capture];
        const FruitletTruth* ft = L ? L->Truth(L->FruitletOf(p.detection)) : nullptr;
        const DiameterEstimate& e = fit(p.capture, p.detection);
        if (ft && e.ok) shot_abserr.push_back(std::abs(e.diameter_mm - ft->diameter_mm));
      }
    T.dates_measured = static_cast<int>(abserr.size());
    T.median_abs_error_mm = Median(abserr);
    T.p90_abs_error_mm = NearestRankQuantile(abserr, 0.9);
    double s = 0;
    for (double e : err) s += e;
    T.mean_error_mm = err.empty() ? 0 : s / err.size();
    T.shots_measured = static_cast<int>(shot_abserr.size());
    T.shot_median_abs_error_mm = Median(shot_abserr);
    // Per track.
    std::map<std::pair<size_t, int>, const FruitletRecord*> best;  // (cluster, true id) -> longest rated track
    std::set<std::pair<size_t, int>> seen;
    for (const FruitletRecord& r : rep.fruitlets) {
      for (const TrackPoint& p : r.track.points)
        if (p.primary && labels[p.capture]) {
          const int fid = labels[p.capture]->FruitletOf(p.detection);
          if (fid >= 0) seen.insert({r.cluster, fid});
        }
      if (r.fate == Fate::kUnknown || !r.truth_drops) continue;
      ++T.tracks_rated;
      T.tracks_agree += (r.fate == Fate::kDrop) == *r.truth_drops;
      auto& b = best[{r.cluster, r.truth_fruitlet}];
      if (!b || r.dates.size() > b->dates.size()) b = &r;
    }
    for (const auto& key : seen) {
      ++T.fruitlets;
      std::optional<bool> drops;
      auto it = best.find(key);
      if (it != best.end()) drops = it->second->truth_drops;
      if (!drops)  // unrated: its fate from any labelled capture of its cluster
        for (const auto& shots : rep.clusters[key.first].shots)
          for (size_t ci : shots)
            if (!drops && labels[ci])
              if (const FruitletTruth* ft = labels[ci]->Truth(key.second)) drops = ft->drops;
      if (!drops) continue;
      ++(*drops ? T.fruitlets_drop : T.fruitlets_persist);
      if (it == best.end()) continue;
      ++T.fruitlets_rated;
      const bool pred_drop = it->second->fate == Fate::kDrop;
      if (pred_drop == *drops) {
        ++T.fruitlets_agree;
        ++(*drops ? T.fruitlets_drop_predicted_drop : T.fruitlets_persist_predicted_persist);
      }
    }
  }
  return rep;
}

}  // namespace pomona
