// Evaluation of an association method on a dataset (`pomona eval`, pomona.evaluate): every pair
// of a split run as one batch, scored against the captures' labels (precision, recall and F1
// per pair, as the paper reports them, plus micro totals), overall and by day gap.
#pragma once
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "pipeline/assoc/association.h"
#include "pipeline/assoc/associator.h"
#include "pipeline/capture/dataset.h"
#include "pipeline/methods/methods.h"
#include "runtime/context.h"

namespace pomona {

struct EvalOptions {
  std::string split = "test";  // train | val | test | all
  // The method; `scans` is set from the dataset (scan captures take the plant model by default).
  AssociatorOptions method;
};

struct EvalReport {
  std::string method, split;
  ScoreSummary overall;
  std::map<int, ScoreSummary> by_gap;
};

// Whether the pairs' captures are laser scans (clouds.ply in the capture folder).
bool ScanPairs(const Dataset& ds, const std::vector<Pair>& pairs);
// The pairs of a split ("all": every pair); an empty split is an error naming pairs.json.
Result<std::vector<Pair>> SplitPairs(const Dataset& ds, const std::string& split);
// Scores `method` on `pairs`, whose captures' clouds are there (scans, or DATASET/clouds/ after
// `pomona extract-dataset`; the CLI extracts missing ones first). Detections whose mask gave no
// cloud count as neither truth nor prediction, as in tools/train/evaluate.py.
Result<EvalReport> EvaluatePairs(const Dataset& ds, const std::vector<Pair>& pairs, Associator& method,
                                 const std::string& split);
// Dataset folder to report, the method made here (ctx: the device for the transformer; null
// makes one).
Result<EvalReport> EvaluateDataset(const std::string& dir, EvalOptions options, std::shared_ptr<Context> ctx = nullptr);

nlohmann::json SummaryJson(const ScoreSummary& s);
// {method, split, overall, by_day_gap: {gap: summary}}: `pomona eval --json`.
nlohmann::json EvalReportJson(const EvalReport& r);

}  // namespace pomona
