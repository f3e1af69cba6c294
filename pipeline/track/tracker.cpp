#include "pipeline/track/tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "pipeline/assoc/capture_cluster.h"
#include "pipeline/capture/tag_detect.h"
#include "pipeline/synth/synth.h"
#include "pipeline/clouds/cloud_ply.h"
#include "pipeline/growth/tracks.h"
#include "pipeline/matcher/model_path.h"
#include "pipeline/track/track_association.h"

namespace pomona {
namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// A stored capture as the associator sees it: its masks (those with a cloud carry it), its
// centring offset and tag.
ClusterCloud FromStore(const StoredCapture& c, const std::vector<StoredObservation>& obs) {
  ClusterCloud cc;
  cc.source = c.name;
  cc.offset = c.offset;
  cc.tag_id = c.tag_id;
  for (const auto& o : obs) cc.fruitlets.push_back({o.mask, o.points});
  return cc;
}

}  // namespace

Result<std::unique_ptr<Tracker>> Tracker::Open(const std::string& store_path, const TrackerOptions& options,
                                               std::shared_ptr<Context> ctx) {
  if (options.history < 1) return Fail("tracker: history must be at least 1 capture");
  std::unique_ptr<Tracker> t(new Tracker);
  t->opt_ = options;
  POMONA_ASSIGN(t->store_, SeasonStore::Open(store_path));
  if (!ctx) {
    POMONA_ASSIGN(ctx, Context::Create());
  }
  t->ctx_ = ctx;
  // Warm-up: the extractor's device ops and an AprilTag detector (its decode table) are made
  // here rather than at the first capture, whose answer is as urgent as any other's.
  POMONA_ASSIGN(auto x, CaptureExtractor::Create(ctx, options.extract));
  t->extractor_ = std::make_unique<CaptureExtractor>(std::move(x));
  if (options.extract.detect_tag) WarmTagDetectors(1);
  POMONA_ASSIGN(t->associator_, MakeAssociator(options.method, ctx));
  if (options.warm_up) POMONA_TRY(t->WarmUp());
  t->method_ = t->associator_->name();
  if (options.method.method == "transformer") {
    POMONA_ASSIGN(std::string path, ResolveModelPath(options.method.model, options.method.ablation));
    t->model_ = std::filesystem::path(path).filename().string();
  } else {
    t->model_ = options.method.params.empty() ? "defaults" : std::filesystem::path(options.method.params).filename().string();
  }
  return t;
}

Status Tracker::WarmUp() {
  const SynthParams p;
  POMONA_ASSIGN(RigCatalog rigs, LoadRigs(p));
  const std::string date = p.season_starts.at(0);
  POMONA_ASSIGN(Capture c, SynthesizeCapture(p, rigs, 0, 0, 0, 0, date));
  c.name = "warm-up";
  POMONA_ASSIGN(auto cc, extractor_->Run({&c}));
  // The transformer's first run sizes its buffers; the baselines keep nothing between pairs
  // (and Feat-Assoc reads the capture folders, which a synthetic capture has none of).
  if (opt_.method.method != "transformer") return {};
  const ClusterCloud cloud = ClusterFromPly(ToPly(cc[0]), c.name);
  POMONA_ASSIGN(auto warm, associator_->Run({{&cloud, &cloud}}));
  (void)warm;
  return {};
}

Result<TrackResult> Tracker::Existing(const StoredCapture& c) {
  TrackResult r;
  r.capture = c.name;
  r.capture_id = c.id;
  r.date = c.date;
  r.already = true;
  POMONA_ASSIGN(auto clusters, store_->Clusters());
  for (const auto& k : clusters)
    if (k.id == c.cluster) r.cluster = k;
  POMONA_ASSIGN(auto obs, store_->Observations(c.id, false));
  for (const auto& o : obs) r.fruitlets.push_back({o.mask, o.fruitlet, o.number, false, o.score, o.diameter_mm, o.centroid});
  return r;
}

Result<TrackResult> Tracker::AddCapture(const Capture& capture) {
  const auto t0 = Clock::now();
  POMONA_ASSIGN(auto have, store_->FindCapture(capture.name));
  if (have) return Existing(*have);
  std::vector<StageTime> lat;
  ClusterCloud cloud;
  if (capture.IsScan()) {
    cloud = ClusterFromPly(*capture.clouds, capture.name);
  } else {
    POMONA_ASSIGN(auto cc, extractor_->Run({&capture}));
    const ExtractTimes& e = cc[0].times;
    lat = {{"stereo", e.stereo_ms, ""}, {"refine", e.refine_ms, ""}, {"tag", e.tag_ms, ""}, {"clouds", e.clouds_ms, ""}};
    cloud = ClusterFromPly(ToPly(cc[0]), capture.name);
  }
  lat.push_back({"extract", Ms(t0), "wall"});
  return AddClouds({capture.name, capture.cluster_id, capture.date, capture.tag_id}, cloud, std::move(lat));
}

Result<TrackResult> Tracker::AddCaptureFolder(const std::string& dir) {
  const auto t0 = Clock::now();
  POMONA_ASSIGN(Capture meta, Capture::Load(dir, /*load_images=*/false));
  POMONA_ASSIGN(auto have, store_->FindCapture(meta.name));
  if (have) return Existing(*have);
  POMONA_ASSIGN(Capture c, Capture::Load(dir, CaptureFiles::ForExtraction()));
  const double load_ms = Ms(t0);
  POMONA_ASSIGN(TrackResult r, AddCapture(c));
  r.latency.insert(r.latency.begin(), {"load", load_ms, "capture folder"});
  r.total_ms += load_ms;
  return r;
}

Result<TrackResult> Tracker::AddClouds(const CaptureInfo& info, const ClusterCloud& cloud, std::vector<StageTime> latency) {
  const auto t0 = Clock::now();
  if (!IsValidDate(info.date)) return Fail(info.name + "/capture.json: bad date '" + info.date + "'");
  double before = 0;
  for (const auto& s : latency)
    if (s.stage == "extract") before = s.ms;

  // Reading the track and writing the capture are one transaction: a second process adding a
  // capture of the same cluster waits here, and then sees this one in the track.
  auto ts = Clock::now();
  POMONA_ASSIGN(SeasonStore::Transaction tx, store_->Begin());
  POMONA_ASSIGN(auto have, store_->FindCapture(info.name));
  if (have) return Existing(*have);

  const auto [tag, source] = ClusterTagOf(cloud.tag_id, info.json_tag_id);
  const std::string key = SeasonStore::ClusterKey(tag, info.cluster_id);
  POMONA_ASSIGN(auto cluster, store_->FindCluster(key));
  std::vector<StoredCapture> recent;
  std::vector<ClusterCloud> hist_clouds;
  std::vector<HistoryCapture> history;
  if (cluster) {
    POMONA_ASSIGN(recent, store_->RecentCaptures(cluster->id, info.date, opt_.history));
    hist_clouds.reserve(recent.size());
    for (const auto& c : recent) {
      POMONA_ASSIGN(auto obs, store_->Observations(c.id, /*with_points=*/true));
      hist_clouds.push_back(FromStore(c, obs));
      HistoryCapture h;
      for (const auto& o : obs)
        if (o.fruitlet > 0) h.fruitlet_of[o.mask] = o.fruitlet;
      history.push_back(std::move(h));
    }
    for (size_t i = 0; i < history.size(); ++i) history[i].cloud = &hist_clouds[i];
  }
  latency.push_back({"history", Ms(ts), std::to_string(history.size()) + " captures"});

  ts = Clock::now();
  POMONA_ASSIGN(std::vector<TrackMatch> matches, AssociateWithTrack(cloud, history, *associator_, opt_.min_score));
  latency.push_back({"associate", Ms(ts), std::to_string(history.size()) + " pairs"});

  ts = Clock::now();
  NewCapture nc;
  nc.name = info.name;
  nc.date = info.date;
  nc.cluster_id = info.cluster_id;
  nc.tag_source = ToString(source);
  nc.tag_id = cloud.tag_id;
  nc.cluster_tag = tag;
  nc.offset = cloud.offset;
  nc.method = method_;
  nc.model = model_;
  std::map<int, const TrackMatch*> match_of;
  for (const auto& m : matches) match_of[m.mask] = &m;
  std::vector<const Fruitlet*> fruitlets;
  for (const auto& f : cloud.fruitlets) fruitlets.push_back(&f);
  std::sort(fruitlets.begin(), fruitlets.end(), [](const Fruitlet* a, const Fruitlet* b) { return a->id < b->id; });
  for (const Fruitlet* f : fruitlets) {
    NewObservation o;
    o.mask = f->id;
    if (!f->points.empty()) {
      o.points = &f->points;
      o.centroid = f->Centroid() + cloud.offset;
      const DiameterEstimate d = FitDiameter(f->points, -cloud.offset, opt_.diameter);
      if (d.ok) o.diameter_mm = d.diameter_mm;
      auto m = match_of.find(f->id);
      if (m != match_of.end() && m->second->fruitlet > 0) {
        o.fruitlet = m->second->fruitlet;
        o.score = m->second->score;
      } else {
        o.new_fruitlet = true;
      }
    }
    nc.observations.push_back(o);
  }
  latency.push_back({"diameter", Ms(ts), ""});

  ts = Clock::now();
  POMONA_ASSIGN(const int64_t id, store_->Add(nc));
  POMONA_ASSIGN(auto stored, store_->Observations(id, false));  // the numbers of the new fruitlets
  POMONA_ASSIGN(auto cl, store_->FindCluster(key));
  POMONA_TRY(tx.Commit());
  latency.push_back({"store", Ms(ts), "one transaction"});

  TrackResult r;
  r.capture = info.name;
  r.capture_id = id;
  r.cluster = cl ? *cl : StoredCluster{};
  r.date = info.date;
  r.history = static_cast<int>(history.size());
  for (size_t i = 0; i < stored.size(); ++i) {
    const auto& o = stored[i];
    const bool is_new = i < nc.observations.size() && nc.observations[i].new_fruitlet;
    r.fruitlets.push_back({o.mask, o.fruitlet, o.number, is_new, o.score, o.diameter_mm, o.centroid});
  }
  r.latency = std::move(latency);
  r.total_ms = before + Ms(t0);
  return r;
}

Result<std::vector<StoredObservation>> Tracker::CaptureObservations(const std::string& capture) {
  POMONA_ASSIGN(auto c, store_->FindCapture(capture));
  if (!c) return Fail(store_->path() + ": no capture '" + capture + "'");
  return store_->Observations(c->id, false);
}

Result<std::vector<StoredObservation>> Tracker::FruitletObservations(int64_t fruitlet) {
  return store_->FruitletObservations(fruitlet, false);
}

std::string TrackResultJson(const TrackResult& r) {
  nlohmann::json j;
  j["capture"] = r.capture;
  j["date"] = r.date;
  j["cluster"] = {{"id", r.cluster.id}, {"key", r.cluster.key}, {"cluster_id", r.cluster.cluster_id},
                  {"tag_id", r.cluster.tag_id >= 0 ? nlohmann::json(r.cluster.tag_id) : nlohmann::json(nullptr)}};
  if (r.already) j["already_in_store"] = true;
  j["history"] = r.history;
  nlohmann::json masks = nlohmann::json::array();
  for (const auto& f : r.fruitlets) {
    nlohmann::json m = {{"mask", f.mask}};
    if (f.fruitlet > 0) {
      m["fruitlet"] = f.fruitlet;
      m["number"] = f.number;
      m["new"] = f.is_new;
      m["score"] = f.score;
      m["diameter_mm"] = f.diameter_mm ? nlohmann::json(*f.diameter_mm) : nlohmann::json(nullptr);
    } else {
      m["fruitlet"] = nullptr;  // no cloud
    }
    masks.push_back(m);
  }
  j["masks"] = masks;
  nlohmann::json lat = nlohmann::json::object();
  for (const auto& s : r.latency) lat[s.stage] = std::round(s.ms * 100) / 100;
  lat["total"] = std::round(r.total_ms * 100) / 100;
  j["latency_ms"] = lat;
  return j.dump();
}

}  // namespace pomona
