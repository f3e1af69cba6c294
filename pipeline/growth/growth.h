// `pomona growth` as a library call: captures of many clusters over days -> tracks ->
// per-date diameters (diameter.h), growth rates and the fruitlet growth rate model's
// drop / persist predictions with the samples' fruit set (fruit_set.h), and, where the
// captures carry labels.json, a check against the truth (true diameters, true fate).
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "pipeline/assoc/associator.h"
#include "pomona/labels.h"
#include "pipeline/growth/diameter.h"
#include "pipeline/growth/fruit_set.h"
#include "pipeline/growth/tracks.h"

namespace pomona {

struct GrowthOptions {
  DiameterOptions diameter;
  FruitSetOptions fruit_set;
  SampleBy sample = SampleBy::kDates;
};

struct FruitletDate {
  int date = 0;                       // index into the cluster's dates
  double day = 0;                     // days since the cluster's first date
  size_t capture = 0;                 // the primary shot's capture index and detection id
  int detection = -1;
  std::optional<double> diameter_mm;  // median over the shots that gave an estimate
  std::vector<double> shot_diameters_mm;
  int truth_fruitlet = -1;            // labels: the fruitlet of the primary detection
  double truth_diameter_mm = -1;      // labels: its true caliper diameter (-1: unknown)
};

struct FruitletRecord {
  size_t cluster = 0;                 // index into GrowthReport::clusters
  int fruitlet = 0;                   // 1-based within the cluster
  Track track;
  std::vector<FruitletDate> dates;    // one per measured date
  std::optional<double> rate_mm_per_day;
  Fate fate = Fate::kUnknown;
  size_t sample = 0;                  // index into GrowthReport::samples
  int truth_fruitlet = -1;            // labels: the most frequent true fruitlet of its detections
  std::optional<bool> truth_drops;
};

struct SampleSummary {
  std::string key;                    // dates joined by ',' (kDates), the cluster, or "all"
  std::vector<size_t> clusters;
  FruitSetResult result;              // fate indexed by the sample's fruitlets, in record order
};

struct TruthCheck {
  bool available = false;
  int dates_measured = 0;             // per-date diameters with a true diameter
  double median_abs_error_mm = 0, mean_error_mm = 0, p90_abs_error_mm = 0;
  int shots_measured = 0;
  double shot_median_abs_error_mm = 0;
  int tracks_rated = 0, tracks_agree = 0;        // rated tracks with a true fruitlet
  int fruitlets = 0;                  // true fruitlets detected in some primary shot
  int fruitlets_rated = 0, fruitlets_agree = 0;  // via the longest rated track holding them
  int fruitlets_drop = 0, fruitlets_drop_predicted_drop = 0;
  int fruitlets_persist = 0, fruitlets_persist_predicted_persist = 0;
};

struct GrowthReport {
  std::vector<GrowthCapture> captures;
  std::vector<ClusterSeries> clusters;
  std::vector<FruitletRecord> fruitlets;   // by cluster, then fruitlet
  std::vector<SampleSummary> samples;
  int rated = 0, persist = 0;
  double fruit_set = 0;                    // persist / rated over all samples
  std::vector<std::string> notes;
  TruthCheck truth;
  size_t associations = 0;
};

// labels[i] (may be null) is the truth of captures[i].
Result<GrowthReport> AnalyseGrowth(const std::vector<GrowthCapture>& captures, const std::vector<const Labels*>& labels,
                                   Associator& associator, const GrowthOptions& options = {});

// The same from tracks made elsewhere (e.g. the season store's persistent fruitlets):
// tracks[k] are cluster k's, numbered in the order given (fruitlet = position + 1).
Result<GrowthReport> GrowthFromTracks(const std::vector<GrowthCapture>& captures, const std::vector<const Labels*>& labels,
                                      const std::vector<ClusterSeries>& clusters,
                                      const std::vector<std::vector<Track>>& tracks, const GrowthOptions& options = {});

}  // namespace pomona
