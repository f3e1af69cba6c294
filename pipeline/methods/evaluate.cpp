#include "pipeline/methods/evaluate.h"

#include <filesystem>
#include <nlohmann/json.hpp>

#include "pipeline/assoc/dataset_clouds.h"
#include "pipeline/methods/methods.h"

namespace pomona {

bool ScanPairs(const Dataset& ds, const std::vector<Pair>& pairs) {
  return !pairs.empty() && std::filesystem::exists(std::filesystem::path(ds.dir) / pairs[0].a / "clouds.ply");
}

Result<std::vector<Pair>> SplitPairs(const Dataset& ds, const std::string& split) {
  std::vector<Pair> pairs = split == "all" ? ds.pairs : ds.PairsOfSplit(split);
  if (pairs.empty()) return Fail(ds.dir + "/pairs.json: no pairs in split '" + split + "'");
  return pairs;
}

Result<EvalReport> EvaluatePairs(const Dataset& ds, const std::vector<Pair>& pairs, Associator& method,
                                 const std::string& split) {
  std::map<std::string, ClusterCloud> clouds;
  std::map<std::string, std::map<int, int>> labels;
  for (const auto& p : pairs)
    for (const auto& name : {p.a, p.b}) {
      if (clouds.count(name)) continue;
      POMONA_ASSIGN(clouds[name], LoadCaptureClouds(ds, name));
      POMONA_ASSIGN(auto l, LoadDetectionLabels(ds, name));
      std::map<int, int> with_cloud;
      for (const auto& f : clouds[name].fruitlets)
        if (!f.points.empty() && l.count(f.id)) with_cloud[f.id] = l.at(f.id);
      labels[name] = std::move(with_cloud);
    }
  std::vector<CloudPair> batch;
  for (const auto& p : pairs) batch.emplace_back(&clouds[p.a], &clouds[p.b]);
  POMONA_ASSIGN(auto results, method.Run(batch));
  EvalReport r;
  r.method = method.name();
  r.split = split;
  for (size_t i = 0; i < pairs.size(); ++i) {
    const auto s = Score(results[i], labels[pairs[i].a], labels[pairs[i].b]);
    r.overall.Add(s);
    r.by_gap[pairs[i].day_gap].Add(s);
  }
  r.overall.Finish();
  for (auto& [g, s] : r.by_gap) s.Finish();
  return r;
}

Result<EvalReport> EvaluateDataset(const std::string& dir, EvalOptions options, std::shared_ptr<Context> ctx) {
  POMONA_ASSIGN(auto ds, Dataset::Load(dir));
  POMONA_ASSIGN(auto pairs, SplitPairs(ds, options.split));
  options.method.scans = ScanPairs(ds, pairs);
  if (UsesDevice(options.method) && !ctx) {
    POMONA_ASSIGN(ctx, Context::Create());
  }
  POMONA_ASSIGN(auto method, MakeAssociator(options.method, ctx));
  POMONA_ASSIGN(auto r, EvaluatePairs(ds, pairs, *method, options.split));
  r.method = MethodName(*method, options.method);
  return r;
}

nlohmann::json SummaryJson(const ScoreSummary& s) {
  return {{"pairs", s.pairs},         {"precision", s.precision},         {"recall", s.recall},
          {"f1", s.f1},               {"micro_precision", s.micro_precision}, {"micro_recall", s.micro_recall},
          {"micro_f1", s.micro_f1}};
}

nlohmann::json EvalReportJson(const EvalReport& r) {
  nlohmann::json j = {{"method", r.method}, {"split", r.split}, {"overall", SummaryJson(r.overall)}};
  for (const auto& [g, s] : r.by_gap) j["by_day_gap"][std::to_string(g)] = SummaryJson(s);
  return j;
}

}  // namespace pomona
