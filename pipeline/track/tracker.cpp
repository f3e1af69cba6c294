#include "pomona/tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "pipeline/assoc/associator.h"
#include "pipeline/assoc/capture_cluster.h"
#include "pipeline/capture/file_util.h"
#include "pipeline/capture/tag_detect.h"
#include "pipeline/clouds/capture_clouds.h"
#include "pipeline/clouds/cloud_ply.h"
#include "pipeline/growth/diameter.h"
#include "pipeline/growth/tracks.h"
#include "pipeline/matcher/model_path.h"
#include "pipeline/methods/methods.h"
#include "pipeline/synth/synth.h"
#include "pipeline/track/store.h"
#include "pipeline/track/track_association.h"
#include "runtime/context.h"
#include "runtime/ms_since.h"

namespace pomona {
namespace {

using Clock = std::chrono::steady_clock;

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

// What a Tracker holds: the season store, the extractor made at Open and kept for the season,
// and the associator.
struct Tracker::Impl {
  TrackerOptions opt;
  std::shared_ptr<Context> ctx;
  std::unique_ptr<SeasonStore> store;
  std::unique_ptr<Associator> associator;
  std::unique_ptr<CaptureExtractor> extractor;
  std::string method, model;

  Status WarmUp();
  Result<TrackResult> Existing(const StoredCapture& c);
};

Tracker::Tracker() : impl_(std::make_unique<Impl>()) {}
Tracker::~Tracker() = default;
const std::string& Tracker::method() const { return impl_->method; }
const std::string& Tracker::model() const { return impl_->model; }

Result<std::unique_ptr<Tracker>> Tracker::Open(const std::string& store_path, const TrackerOptions& options,
                                               std::shared_ptr<Context> ctx) {
  if (options.history < 1) return Fail("tracker: history must be at least 1 capture");
  std::unique_ptr<Tracker> t(new Tracker);
  t->impl_->opt = options;
  POMONA_ASSIGN(t->impl_->store, SeasonStore::Open(store_path));
  if (!ctx) {
    POMONA_ASSIGN(ctx, Context::Create());
  }
  t->impl_->ctx = ctx;
  // Warm-up: the extractor's device ops and an AprilTag detector (its decode table) are made
  // here rather than at the first capture, whose answer is as urgent as any other's.
  const CaptureCloudOptions extract;  // the defaults: TrackerOptions has no extraction settings
  POMONA_ASSIGN(auto x, CaptureExtractor::Create(ctx, extract));
  t->impl_->extractor = std::make_unique<CaptureExtractor>(std::move(x));
  if (extract.detect_tag) WarmTagDetectors(1);
  POMONA_ASSIGN(t->impl_->associator, MakeAssociator(options.method, ctx));
  if (options.warm_up) POMONA_TRY(t->impl_->WarmUp());
  t->impl_->method = t->impl_->associator->name();
  if (options.method.method == "transformer") {
    POMONA_ASSIGN(std::string path, ResolveModelPath(options.method.model, options.method.ablation));
    t->impl_->model = std::filesystem::path(path).filename().string();
  } else {
    t->impl_->model = options.method.params.empty() ? "defaults" : std::filesystem::path(options.method.params).filename().string();
  }
  return t;
}

Status Tracker::Impl::WarmUp() {
  const SynthParams p;
  POMONA_ASSIGN(RigCatalog rigs, LoadRigs(p));
  const std::string date = p.season_starts.at(0);
  POMONA_ASSIGN(Capture c, SynthesizeCapture(p, rigs, 0, 0, 0, 0, date));
  c.name = "warm-up";
  // Through a folder, as AddCaptureFolder reads one: the reading threads' buffers and
  // decoders are sized here too (without its disparity the capture reads both images, as a
  // robot's capture does).
  c.disparity = cv::Mat();
  const std::string dir = TempSibling((std::filesystem::temp_directory_path() / "pomona-warm-up").string());
  if (c.Save(dir).ok()) {
    auto read = Capture::Load(dir, CaptureFiles::ForExtraction());
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
    if (read.ok()) c = std::move(*read);
  }
  POMONA_ASSIGN(auto cc, extractor->Run({&c}));
  // The transformer's first run sizes its buffers; the baselines keep nothing between pairs
  // (and Feat-Assoc reads the capture folders, which a synthetic capture has none of).
  if (opt.method.method != "transformer") return {};
  const ClusterCloud cloud = ClusterFromPly(ToPly(cc[0]), c.name);
  POMONA_ASSIGN(auto warm, associator->Run({{&cloud, &cloud}}));
  (void)warm;
  return {};
}

Result<TrackResult> Tracker::Impl::Existing(const StoredCapture& c) {
  TrackResult r;
  r.capture = c.name;
  r.capture_id = c.id;
  r.date = c.date;
  r.already = true;
  POMONA_ASSIGN(auto clusters, store->Clusters());
  for (const auto& k : clusters)
    if (k.id == c.cluster) r.cluster = k;
  POMONA_ASSIGN(auto obs, store->Observations(c.id, false));
  for (const auto& o : obs) r.fruitlets.push_back({o.mask, o.fruitlet, o.number, false, o.score, o.diameter_mm, o.centroid});
  return r;
}

Result<TrackResult> Tracker::AddCapture(const Capture& capture) {
  const auto t0 = Clock::now();
  POMONA_ASSIGN(auto have, impl_->store->FindCapture(capture.name));
  if (have) return impl_->Existing(*have);
  std::vector<StageTime> lat;
  ClusterCloud cloud;
  if (capture.IsScan()) {
    cloud = ClusterFromPly(*capture.clouds, capture.name);
  } else {
    POMONA_ASSIGN(auto cc, impl_->extractor->Run({&capture}));
    const ExtractTimes& e = cc[0].times;
    lat = {{"stereo", e.stereo_ms, ""}, {"refine", e.refine_ms, ""}, {"tag", e.tag_ms, ""}, {"clouds", e.clouds_ms, ""}};
    cloud = ClusterFromPly(ToPly(cc[0]), capture.name);
  }
  lat.push_back({"extract", MsSince(t0), "wall"});
  return AddClouds({capture.name, capture.cluster_id, capture.date, capture.tag_id}, cloud, std::move(lat));
}

Result<TrackResult> Tracker::AddCaptureFolder(const std::string& dir) {
  const auto t0 = Clock::now();
  POMONA_ASSIGN(Capture meta, Capture::Load(dir, /*load_images=*/false));
  POMONA_ASSIGN(auto have, impl_->store->FindCapture(meta.name));
  if (have) return impl_->Existing(*have);
  POMONA_ASSIGN(Capture c, Capture::Load(dir, CaptureFiles::ForExtraction()));
  const double load_ms = MsSince(t0);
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
  POMONA_ASSIGN(SeasonStore::Transaction tx, impl_->store->Begin());
  POMONA_ASSIGN(auto have, impl_->store->FindCapture(info.name));
  if (have) return impl_->Existing(*have);

  const auto [tag, source] = ClusterTagOf(cloud.tag_id, info.json_tag_id);
  const std::string key = SeasonStore::ClusterKey(tag, info.cluster_id);
  POMONA_ASSIGN(auto cluster, impl_->store->FindCluster(key));
  std::vector<StoredCapture> recent;
  std::vector<ClusterCloud> hist_clouds;
  std::vector<HistoryCapture> history;
  if (cluster) {
    POMONA_ASSIGN(recent, impl_->store->RecentCaptures(cluster->id, info.date, impl_->opt.history));
    hist_clouds.reserve(recent.size());
    for (const auto& c : recent) {
      POMONA_ASSIGN(auto obs, impl_->store->Observations(c.id, /*with_points=*/true));
      hist_clouds.push_back(FromStore(c, obs));
      HistoryCapture h;
      for (const auto& o : obs)
        if (o.fruitlet > 0) h.fruitlet_of[o.mask] = o.fruitlet;
      history.push_back(std::move(h));
    }
    for (size_t i = 0; i < history.size(); ++i) history[i].cloud = &hist_clouds[i];
  }
  latency.push_back({"history", MsSince(ts), std::to_string(history.size()) + " captures"});

  ts = Clock::now();
  POMONA_ASSIGN(std::vector<TrackMatch> matches, AssociateWithTrack(cloud, history, *impl_->associator, impl_->opt.min_score));
  latency.push_back({"associate", MsSince(ts), std::to_string(history.size()) + " pairs"});

  ts = Clock::now();
  NewCapture nc;
  nc.name = info.name;
  nc.date = info.date;
  nc.cluster_id = info.cluster_id;
  nc.tag_source = ToString(source);
  nc.tag_id = cloud.tag_id;
  nc.cluster_tag = tag;
  nc.offset = cloud.offset;
  nc.method = impl_->method;
  nc.model = impl_->model;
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
      const DiameterEstimate d = FitDiameter(f->points, -cloud.offset);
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
  latency.push_back({"diameter", MsSince(ts), ""});

  ts = Clock::now();
  POMONA_ASSIGN(const int64_t id, impl_->store->Add(nc));
  POMONA_ASSIGN(auto stored, impl_->store->Observations(id, false));  // the numbers of the new fruitlets
  POMONA_ASSIGN(auto cl, impl_->store->FindCluster(key));
  POMONA_TRY(tx.Commit());
  latency.push_back({"store", MsSince(ts), "one transaction"});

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
  r.total_ms = before + MsSince(t0);
  return r;
}

Result<std::vector<StoredObservation>> Tracker::CaptureObservations(const std::string& capture) {
  POMONA_ASSIGN(auto c, impl_->store->FindCapture(capture));
  if (!c) return Fail(impl_->store->path() + ": no capture '" + capture + "'");
  return impl_->store->Observations(c->id, false);
}

Result<std::vector<StoredObservation>> Tracker::FruitletObservations(int64_t fruitlet) {
  return impl_->store->FruitletObservations(fruitlet, false);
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
