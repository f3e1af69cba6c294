// pomona eval-track DATASET [--split test|val|train|all] [--history K] [--min-score S] [--json] [--store-prefix P]
// The tracker as a tracker: the split's captures replayed in date order through the same code
// as `pomona track` (clouds from DATASET/clouds/, extracted first where missing), twice: with
// track-level association (each capture against the cluster's last K captures) and with
// chained pairwise association (against the latest one only). Persistent ids are scored against
// labels.json with the multi-object tracking measures (pipeline/track/mot_metrics.h), and every
// pair of the split is scored as `eval` scores a method (two masks share an id = matched), by
// day gap.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "pipeline/assoc/dataset_clouds.h"
#include "pipeline/track/mot_metrics.h"
#include "pomona/tracker.h"
#include "tools/pomona/args.h"
#include "tools/pomona/command.h"
#include "tools/pomona/extract_missing.h"

namespace pomona::cli {
namespace {

const char* kUsage =
    "usage: pomona eval-track DATASET [--split test|val|train|all] [--history K] [--min-score S] [--json]\n"
    "                         [--store-prefix P] [--method transformer|icp|desc] [--model F] [--params F]\n"
    "  --history: captures the track-level rule matches against (default 9); the chained rule uses 1\n"
    "  --min-score: summed match score an id needs, both rules (default 0)\n"
    "  --store-prefix: keep the replays' season stores as P.track.db and P.chain.db (default: in memory)\n";

struct ReplayResult {
  std::string rule;
  int history = 0;
  MotSummary mot;
  ScoreSummary pairs;
  std::map<int, ScoreSummary> by_gap;
  double mean_associate_ms = 0;
};

nlohmann::json SummaryJson(const ScoreSummary& s) {
  return {{"pairs", s.pairs}, {"precision", s.precision}, {"recall", s.recall}, {"f1", s.f1}, {"micro_f1", s.micro_f1}};
}

int EvalTrack(const std::vector<std::string>& argv) {
  Args args(argv, {"--split", "--history", "--min-score", "--store-prefix", "--method", "--model", "--params", "--threads", "--ablation"},
            {"--json"});
  if (args.has("--help")) return std::printf("%s", kUsage), 0;
  if (!args.ok() || args.positional().size() != 1) {
    std::fprintf(stderr, "pomona eval-track: %s\n%s", args.ok() ? "expected one DATASET" : args.error().c_str(), kUsage);
    return kExitUsage;
  }
  const auto history = args.integer("--history", 9, 1);
  if (!history.ok()) return std::fprintf(stderr, "pomona eval-track: %s\n", history.error().c_str()), kExitUsage;
  auto ds = Dataset::Load(args.positional()[0]);
  if (!ds.ok()) return std::fprintf(stderr, "pomona eval-track: %s\n", ds.error().c_str()), kExitError;
  const std::string split = args.get("--split", "test");
  const std::vector<Pair> pairs = split == "all" ? ds->pairs : ds->PairsOfSplit(split);
  if (pairs.empty())
    return std::fprintf(stderr, "pomona eval-track: %s/pairs.json: no pairs in split '%s'\n", ds->dir.c_str(), split.c_str()),
           kExitError;
  auto c = Context::Create();
  if (!c.ok()) return std::fprintf(stderr, "pomona: %s\n", c.error().c_str()), ExitCodeFor(c.code());
  std::shared_ptr<Context> ctx = *c;
  if (const std::string err = ExtractMissingForPairs(*ds, pairs, ctx, "eval-track"); !err.empty())
    return std::fprintf(stderr, "\npomona eval-track: %s\n", err.c_str()), ExitCodeFor(err);

  // The split's captures, their clouds, metadata and labels (masks with a cloud only, as eval).
  std::set<std::string> names;
  for (const auto& p : pairs) names.insert(p.a), names.insert(p.b);
  struct Cap {
    CaptureInfo info;
    ClusterCloud cloud;
    std::map<int, int> labels;
  };
  std::vector<Cap> caps;
  for (const auto& name : names) {
    auto meta = ds->LoadCapture(name, /*load_images=*/false);
    if (!meta.ok()) return std::fprintf(stderr, "pomona eval-track: %s\n", meta.error().c_str()), kExitError;
    auto cloud = LoadCaptureClouds(*ds, name);
    if (!cloud.ok()) return std::fprintf(stderr, "pomona eval-track: %s\n", cloud.error().c_str()), kExitError;
    Cap k{{name, meta->cluster_id, meta->date, meta->tag_id}, std::move(cloud).value(), {}};
    if (meta->labels)
      for (const auto& f : k.cloud.fruitlets)
        if (!f.points.empty()) k.labels[f.id] = meta->labels->FruitletOf(f.id);
    caps.push_back(std::move(k));
  }
  std::stable_sort(caps.begin(), caps.end(), [](const Cap& a, const Cap& b) {
    return a.info.date != b.info.date ? a.info.date < b.info.date : a.info.name < b.info.name;
  });
  std::map<std::string, size_t> index;
  for (size_t i = 0; i < caps.size(); ++i) index[caps[i].info.name] = i;

  std::vector<ReplayResult> results;
  for (const auto& [rule, k] : {std::pair<std::string, int>{"track", int(*history)}, {"chain", 1}}) {
    TrackerOptions to;
    to.method = MethodOptions(args);
    to.history = k;
    to.min_score = std::atof(args.get("--min-score", "0").c_str());
    std::string store = ":memory:";
    if (args.has("--store-prefix")) {
      store = args.get("--store-prefix") + "." + rule + ".db";
      std::error_code ec;
      for (const char* ext : {"", "-wal", "-shm"}) std::filesystem::remove(store + ext, ec);  // a fresh replay
    }
    auto tracker = Tracker::Open(store, to, ctx);
    if (!tracker.ok()) return std::fprintf(stderr, "pomona eval-track: %s\n", tracker.error().c_str()), ExitCodeFor(tracker.code());
    ReplayResult rr;
    rr.rule = rule;
    rr.history = k;
    std::vector<std::map<int, int64_t>> ids(caps.size());
    std::vector<MotFrame> frames;
    double assoc_ms = 0;
    for (size_t i = 0; i < caps.size(); ++i) {
      auto r = (*tracker)->AddClouds(caps[i].info, caps[i].cloud);
      if (!r.ok()) return std::fprintf(stderr, "pomona eval-track: %s\n", r.error().c_str()), kExitError;
      for (const auto& s : r->latency)
        if (s.stage == "associate") assoc_ms += s.ms;
      MotFrame f;
      f.cluster = r->cluster.key;
      for (const auto& tf : r->fruitlets) {
        if (tf.fruitlet > 0) ids[i][tf.mask] = tf.fruitlet;
        auto l = caps[i].labels.find(tf.mask);
        if (l != caps[i].labels.end()) f.detections.push_back({l->second, tf.fruitlet});
      }
      frames.push_back(std::move(f));
      std::fprintf(stderr, "\r%s: %zu / %zu captures", rule.c_str(), i + 1, caps.size());
    }
    std::fprintf(stderr, "\n");
    rr.mot = ScoreTracks(frames);
    rr.mean_associate_ms = caps.empty() ? 0 : assoc_ms / caps.size();
    for (const auto& p : pairs) {
      const size_t a = index[p.a], b = index[p.b];
      Association as;
      std::map<int64_t, int> in_b;
      for (const auto& [mask, id] : ids[b]) in_b[id] = mask;
      for (const auto& [mask, id] : ids[a]) {
        auto it = in_b.find(id);
        if (it != in_b.end()) as.matches.push_back({mask, it->second, 1.f});
      }
      const PairScore s = Score(as, caps[a].labels, caps[b].labels);
      rr.pairs.Add(s);
      rr.by_gap[p.day_gap].Add(s);
    }
    rr.pairs.Finish();
    for (auto& [g, s] : rr.by_gap) s.Finish();
    results.push_back(std::move(rr));
  }

  if (args.has("--json")) {
    nlohmann::json j = {{"dataset", ds->dir}, {"split", split}, {"captures", caps.size()}, {"pairs", pairs.size()}};
    for (const auto& r : results) {
      const MotSummary& m = r.mot;
      nlohmann::json x = {{"history", r.history},
                          {"idf1", m.idf1}, {"idp", m.idp}, {"idr", m.idr}, {"id_switches", m.id_switches},
                          {"fragments", m.fragments}, {"misses", m.misses}, {"false_ids", m.false_ids}, {"mota", m.mota},
                          {"true_detections", m.truth}, {"true_fruitlets", m.true_fruitlets}, {"ids", m.ids},
                          {"mean_associate_ms", r.mean_associate_ms}, {"pairs", SummaryJson(r.pairs)}};
      for (const auto& [g, s] : r.by_gap) x["by_day_gap"][std::to_string(g)] = SummaryJson(s);
      j[r.rule] = x;
    }
    std::printf("%s\n", j.dump(2).c_str());
    return kExitOk;
  }
  std::printf("%s split of %s: %zu captures replayed in date order, %zu pairs\n", split.c_str(), ds->dir.c_str(),
              caps.size(), pairs.size());
  std::printf("  %-12s %6s %6s %6s %9s %9s %7s %9s %6s %7s %6s\n", "rule", "IDF1", "IDP", "IDR", "switches", "fragments",
              "misses", "false ids", "MOTA", "ids", "truth");
  for (const auto& r : results) {
    const MotSummary& m = r.mot;
    std::printf("  %-12s %6.1f %6.1f %6.1f %9ld %9ld %7ld %9ld %6.1f %7ld %6ld\n",
                (r.rule + " (K=" + std::to_string(r.history) + ")").c_str(), 100 * m.idf1, 100 * m.idp, 100 * m.idr,
                m.id_switches, m.fragments, m.misses, m.false_ids, 100 * m.mota, m.ids, m.true_fruitlets);
  }
  std::printf("  pairs scored as eval does (two masks with one id = a match), mean per-pair F1 %% by day gap:\n");
  std::printf("  %-12s %6s", "rule", "all");
  for (const auto& [g, s] : results[0].by_gap) std::printf(" %5d d", g);
  std::printf("\n");
  for (const auto& r : results) {
    std::printf("  %-12s %6.1f", (r.rule + " (K=" + std::to_string(r.history) + ")").c_str(), 100 * r.pairs.f1);
    for (const auto& [g, s] : r.by_gap) std::printf(" %7.1f", 100 * s.f1);
    std::printf("\n");
  }
  return kExitOk;
}

}  // namespace
}  // namespace pomona::cli

POMONA_COMMAND("eval-track", "the tracker replayed over a dataset split: IDF1, ID switches, fragments, MOTA; F1 by day gap",
               pomona::cli::EvalTrack);
