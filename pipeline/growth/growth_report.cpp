#include "pipeline/growth/growth_report.h"

#include <cstdarg>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pipeline/capture/file_util.h"

namespace pomona {
namespace {

std::string Fmt(double v, int digits) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// printf into a std::string.
__attribute__((format(printf, 2, 3))) void Append(std::string& out, const char* format, ...) {
  va_list args, again;
  va_start(args, format);
  va_copy(again, args);
  const int n = std::vsnprintf(nullptr, 0, format, args);
  va_end(args);
  if (n > 0) {
    const size_t at = out.size();
    out.resize(at + static_cast<size_t>(n) + 1);
    std::vsnprintf(out.data() + at, static_cast<size_t>(n) + 1, format, again);
    out.resize(at + static_cast<size_t>(n));
  }
  va_end(again);
}

}  // namespace

std::string GrowthCsv(const GrowthReport& r) {
  std::ostringstream out;
  out << "cluster,tag_id,fruitlet,date,diameter_mm,growth_mm_per_day,prediction\n";
  for (const FruitletRecord& f : r.fruitlets) {
    const ClusterSeries& c = r.clusters[f.cluster];
    for (const FruitletDate& d : f.dates)
      out << CsvField(c.cluster) << ',' << (c.tag_id >= 0 ? std::to_string(c.tag_id) : "") << ',' << f.fruitlet << ','
          << c.dates[d.date] << ',' << (d.diameter_mm ? Fmt(*d.diameter_mm, 2) : "") << ','
          << (f.rate_mm_per_day ? Fmt(*f.rate_mm_per_day, 3) : "") << ',' << ToString(f.fate) << '\n';
  }
  return out.str();
}

Status WriteGrowthCsv(const std::string& path, const GrowthReport& report) {
  return WriteFileAtomic(path, GrowthCsv(report));
}

nlohmann::json GrowthJson(const GrowthReport& r, const std::string& method, const GrowthOptions& o) {
  nlohmann::json j;
  j["method"] = method;
  j["diameter_fit"] = ToString(o.diameter.fit);
  j["sample_by"] = ToString(o.sample);
  j["top_fraction"] = o.fruit_set.top_fraction;
  j["threshold"] = o.fruit_set.threshold;
  j["captures"] = r.captures.size();
  j["associations"] = r.associations;
  j["rated"] = r.rated;
  j["persist"] = r.persist;
  j["fruit_set"] = r.fruit_set;
  j["notes"] = r.notes;
  j["clusters"] = nlohmann::json::array();
  for (size_t k = 0; k < r.clusters.size(); ++k) {
    const ClusterSeries& c = r.clusters[k];
    nlohmann::json jc = {{"cluster", c.cluster}, {"tag_source", ToString(c.source)}, {"dates", c.dates}};
    jc["tag_id"] = c.tag_id >= 0 ? nlohmann::json(c.tag_id) : nlohmann::json(nullptr);
    jc["fruitlets"] = nlohmann::json::array();
    for (const FruitletRecord& f : r.fruitlets) {
      if (f.cluster != k) continue;
      nlohmann::json jf = {{"fruitlet", f.fruitlet}, {"prediction", ToString(f.fate)}, {"sample", r.samples[f.sample].key}};
      jf["growth_mm_per_day"] = f.rate_mm_per_day ? nlohmann::json(*f.rate_mm_per_day) : nlohmann::json(nullptr);
      for (const FruitletDate& d : f.dates) {
        nlohmann::json jd = {{"date", c.dates[d.date]},
                             {"day", d.day},
                             {"capture", r.captures[d.capture].name},
                             {"detection", d.detection},
                             {"shots", d.shot_diameters_mm.size()}};
        jd["diameter_mm"] = d.diameter_mm ? nlohmann::json(*d.diameter_mm) : nlohmann::json(nullptr);
        if (d.truth_diameter_mm > 0) jd["true_diameter_mm"] = d.truth_diameter_mm;
        jf["dates"].push_back(jd);
      }
      if (f.truth_fruitlet >= 0) jf["true_fruitlet"] = f.truth_fruitlet;
      if (f.truth_drops) jf["true_drops"] = *f.truth_drops;
      jc["fruitlets"].push_back(jf);
    }
    j["clusters"].push_back(jc);
  }
  for (const SampleSummary& s : r.samples) {
    nlohmann::json js = {{"sample", s.key},
                         {"clusters", s.clusters.size()},
                         {"reference_rate_mm_per_day", s.result.reference_rate},
                         {"fastest", s.result.top},
                         {"rated", s.result.rated},
                         {"persist", s.result.persist},
                         {"drop", s.result.drop},
                         {"fruit_set", s.result.fruit_set}};
    j["samples"].push_back(js);
  }
  if (r.truth.available) {
    const TruthCheck& t = r.truth;
    auto share = [](int a, int b) { return b ? static_cast<double>(a) / b : 0.0; };
    j["truth"] = {{"dates_measured", t.dates_measured},
                  {"median_abs_error_mm", t.median_abs_error_mm},
                  {"mean_error_mm", t.mean_error_mm},
                  {"p90_abs_error_mm", t.p90_abs_error_mm},
                  {"shots_measured", t.shots_measured},
                  {"shot_median_abs_error_mm", t.shot_median_abs_error_mm},
                  {"tracks_rated", t.tracks_rated},
                  {"tracks_agree", t.tracks_agree},
                  {"track_agreement", share(t.tracks_agree, t.tracks_rated)},
                  {"fruitlets", t.fruitlets},
                  {"fruitlets_rated", t.fruitlets_rated},
                  {"fruitlets_agree", t.fruitlets_agree},
                  {"agreement_of_rated", share(t.fruitlets_agree, t.fruitlets_rated)},
                  {"agreement_of_all", share(t.fruitlets_agree, t.fruitlets)},
                  {"true_drops", t.fruitlets_drop},
                  {"true_drops_predicted_drop", t.fruitlets_drop_predicted_drop},
                  {"true_persists", t.fruitlets_persist},
                  {"true_persists_predicted_persist", t.fruitlets_persist_predicted_persist}};
  }
  return j;
}

std::string GrowthSummary(const GrowthReport& r) {
  std::string out;
  for (size_t k = 0; k < r.clusters.size(); ++k) {
    const ClusterSeries& c = r.clusters[k];
    Append(out, "%s (tag %s, %s): %zu dates\n", c.cluster.c_str(), c.tag_id >= 0 ? std::to_string(c.tag_id).c_str() : "none",
           ToString(c.source), c.dates.size());
    for (const FruitletRecord& f : r.fruitlets) {
      if (f.cluster != k) continue;
      Append(out, "  fruitlet %2d:", f.fruitlet);
      for (const FruitletDate& d : f.dates)
        Append(out, " %s %s", c.dates[d.date].substr(5).c_str(), d.diameter_mm ? Fmt(*d.diameter_mm, 1).c_str() : "-");
      Append(out, "  | %s mm/day  %s\n", f.rate_mm_per_day ? Fmt(*f.rate_mm_per_day, 2).c_str() : "-", ToString(f.fate));
    }
  }
  for (const SampleSummary& s : r.samples)
    Append(out, "sample %s: fastest %d at %.2f mm/day, %d of %d persist (fruit set %.0f%%)\n", s.key.c_str(), s.result.top,
           s.result.reference_rate, s.result.persist, s.result.rated, 100 * s.result.fruit_set);
  Append(out, "predicted fruit set: %d of %d rated fruitlets persist (%.1f%%)\n", r.persist, r.rated, 100 * r.fruit_set);
  if (r.truth.available)
    Append(out, "truth: median |diameter error| %.2f mm over %d dates; prediction agrees for %d of %d rated fruitlets\n",
           r.truth.median_abs_error_mm, r.truth.dates_measured, r.truth.fruitlets_agree, r.truth.fruitlets_rated);
  return out;
}

}  // namespace pomona
