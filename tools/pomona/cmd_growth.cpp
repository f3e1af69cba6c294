// pomona growth CAPTURE... [--method icp|transformer|desc] [--csv OUT.csv] [--plot OUT.png] [--json]
// Fruitlet growth over days and the fruitlet growth rate model's prediction: captures of one
// or many clusters (told apart by their AprilTag) are chained into per-fruitlet tracks, each
// fruitlet's diameter is measured per date from its cloud (pipeline/growth/diameter.h), its
// growth rate fitted, and it is predicted to drop or persist (pipeline/growth/fruit_set.h).
// A CAPTURE argument that is a dataset folder (no capture.json, capture folders inside) stands
// for all its captures. Clouds already extracted by `pomona extract-dataset` (the capture's
// ../clouds/<name>.ply) are used unless --no-cache; other image captures are extracted on the
// device. With labels.json, --json also reports the check against the truth.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "pipeline/methods/methods.h"
#include "pipeline/assoc/capture_cluster.h"
#include "pipeline/capture/file_util.h"
#include "pipeline/growth/growth.h"
#include "tools/pomona/args.h"
#include "tools/pomona/command.h"
#include "tools/pomona/progress.h"

namespace fs = std::filesystem;

namespace pomona::cli {
namespace {

const char* kUsage =
    "usage: pomona growth CAPTURE... [--method icp|transformer|desc] [--csv OUT.csv] [--plot OUT.png] [--json]\n"
    "                     [--sample dates|cluster|all] [--fit sphere|silhouette] [--top-fraction F]\n"
    "                     [--model F.safetensors] [--params F.json] [--batch N] [--no-cache]\n"
    "  CAPTURE: a capture folder, or a dataset folder standing for all its captures\n"
    "  --csv: cluster,tag_id,fruitlet,date,diameter_mm,growth_mm_per_day,prediction (one row per fruitlet and date)\n"
    "  --sample: which fruitlets the fastest-growing reference is taken over (default: clusters measured on the same dates)\n";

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

std::string Csv(const GrowthReport& r) {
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

nlohmann::json Json(const GrowthReport& r, const std::string& method, const GrowthOptions& o) {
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

// One panel per cluster: diameter (mm) against days since its first date, a line per fruitlet;
// persist in blue/green shades, predicted drop in red, unrated in grey.
cv::Mat3b Plot(const GrowthReport& r) {
  const int PW = 420, PH = 300, L = 50, R = 15, T = 34, B = 40;
  const int n = std::max<int>(1, static_cast<int>(r.clusters.size()));
  const int cols = std::min(n, 3), rows = (n + cols - 1) / cols;
  cv::Mat3b img(rows * PH, cols * PW, cv::Vec3b(255, 255, 255));
  const std::vector<cv::Scalar> palette = {{180, 119, 31}, {44, 160, 44}, {189, 103, 148}, {75, 86, 140},
                                           {194, 119, 227}, {34, 189, 188}, {207, 190, 23},  {127, 127, 127}};
  for (size_t k = 0; k < r.clusters.size(); ++k) {
    const ClusterSeries& c = r.clusters[k];
    const int ox = static_cast<int>(k % cols) * PW, oy = static_cast<int>(k / cols) * PH;
    double dmax = 1, ymin = 1e9, ymax = -1e9;
    int persist = 0, rated = 0;
    for (const FruitletRecord& f : r.fruitlets) {
      if (f.cluster != k) continue;
      rated += f.fate != Fate::kUnknown;
      persist += f.fate == Fate::kPersist;
      for (const FruitletDate& d : f.dates) {
        dmax = std::max(dmax, d.day);
        if (d.diameter_mm) ymin = std::min(ymin, *d.diameter_mm), ymax = std::max(ymax, *d.diameter_mm);
      }
    }
    if (ymin > ymax) ymin = 0, ymax = 10;
    ymin = std::floor(ymin - 0.5), ymax = std::ceil(ymax + 0.5);
    auto X = [&](double day) { return ox + L + static_cast<int>(day / dmax * (PW - L - R)); };
    auto Y = [&](double mm) { return oy + PH - B - static_cast<int>((mm - ymin) / (ymax - ymin) * (PH - T - B)); };
    cv::rectangle(img, {ox + L, oy + T}, {ox + PW - R, oy + PH - B}, {0, 0, 0});
    const int ystep = ymax - ymin > 12 ? 4 : ymax - ymin > 6 ? 2 : 1;
    for (int mm = static_cast<int>(ymin); mm <= ymax; mm += ystep) {
      cv::line(img, {ox + L, Y(mm)}, {ox + PW - R, Y(mm)}, {230, 230, 230});
      cv::putText(img, std::to_string(mm), {ox + L - 26, Y(mm) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0});
    }
    for (int d = 0; d <= static_cast<int>(dmax); ++d)
      cv::putText(img, std::to_string(d), {X(d) - 4, oy + PH - B + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0});
    cv::putText(img, "days since " + c.dates[0], {ox + PW / 2 - 60, oy + PH - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0});
    const std::string title = c.cluster + (c.tag_id >= 0 ? " tag " + std::to_string(c.tag_id) : "") + "  mm; fruit set " +
                              std::to_string(persist) + "/" + std::to_string(rated);
    cv::putText(img, title, {ox + L, oy + 22}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
    for (const FruitletRecord& f : r.fruitlets) {
      if (f.cluster != k) continue;
      const cv::Scalar colour = f.fate == Fate::kDrop      ? cv::Scalar(40, 40, 220)
                                : f.fate == Fate::kUnknown ? cv::Scalar(170, 170, 170)
                                                           : palette[(f.fruitlet - 1) % palette.size()];
      cv::Point prev(-1, -1);
      for (const FruitletDate& d : f.dates) {
        if (!d.diameter_mm) continue;
        const cv::Point p(X(d.day), Y(*d.diameter_mm));
        cv::circle(img, p, 3, colour, cv::FILLED, cv::LINE_AA);
        if (prev.x >= 0) cv::line(img, prev, p, colour, 2, cv::LINE_AA);
        prev = p;
      }
      if (prev.x >= 0)
        cv::putText(img, std::to_string(f.fruitlet) + (f.fate == Fate::kDrop ? " drop" : ""), prev + cv::Point(5, 4),
                    cv::FONT_HERSHEY_SIMPLEX, 0.38, colour, 1, cv::LINE_AA);
    }
  }
  return img;
}

// Capture folders named on the command line; a dataset folder stands for its captures.
std::vector<std::string> ExpandCaptures(const std::vector<std::string>& args) {
  std::vector<std::string> out;
  for (const auto& a : args) {
    if (fs::exists(fs::path(a) / "capture.json") || !fs::is_directory(a)) {
      out.push_back(a);
      continue;
    }
    std::vector<std::string> inside;
    for (const auto& e : fs::directory_iterator(a))
      if (e.is_directory() && fs::exists(e.path() / "capture.json")) inside.push_back(e.path().string());
    std::sort(inside.begin(), inside.end());
    if (inside.empty()) out.push_back(a);  // Capture::Load reports it
    out.insert(out.end(), inside.begin(), inside.end());
  }
  return out;
}

std::string CachedCloud(const std::string& dir) {
  const fs::path p = fs::path(dir).lexically_normal();
  const fs::path name = p.filename().empty() ? p.parent_path().filename() : p.filename();
  const fs::path parent = p.filename().empty() ? p.parent_path().parent_path() : p.parent_path();
  const fs::path c = parent / "clouds" / (name.string() + ".ply");
  return fs::exists(c) ? c.string() : "";
}

int Growth(const std::vector<std::string>& argv) {
  Args args(argv,
            {"--method", "--csv", "--plot", "--sample", "--fit", "--top-fraction", "--model", "--params", "--batch"},
            {"--json", "--no-cache"});
  if (args.has("--help")) return std::printf("%s", kUsage), 0;
  if (!args.ok() || args.positional().empty()) {
    std::fprintf(stderr, "pomona growth: %s\n%s", args.ok() ? "expected at least one CAPTURE" : args.error().c_str(), kUsage);
    return kExitUsage;
  }
  GrowthOptions go;
  {
    auto s = ParseSampleBy(args.get("--sample", "dates"));
    auto f = ParseDiameterFit(args.get("--fit", "sphere"));
    if (!s.ok() || !f.ok())
      return std::fprintf(stderr, "pomona growth: %s\n%s", (s.ok() ? f.error() : s.error()).c_str(), kUsage), kExitUsage;
    go.sample = *s;
    go.diameter.fit = *f;
    char* end = nullptr;
    const std::string tf = args.get("--top-fraction", "0.15");
    go.fruit_set.top_fraction = std::strtod(tf.c_str(), &end);
    if (*end || !(go.fruit_set.top_fraction > 0 && go.fruit_set.top_fraction <= 1))
      return std::fprintf(stderr, "pomona growth: --top-fraction must be in (0, 1], got '%s'\n", tf.c_str()), kExitUsage;
  }
  const auto batch_opt = args.integer("--batch", 4, 1);
  if (!batch_opt.ok()) return std::fprintf(stderr, "pomona growth: %s\n", batch_opt.error().c_str()), kExitUsage;
  const int batch = static_cast<int>(*batch_opt);
  const bool use_cache = !args.has("--no-cache");
  const std::vector<std::string> dirs = ExpandCaptures(args.positional());

  // Metadata and labels of every capture; clouds from the cache or extracted in batches.
  std::vector<Capture> caps(dirs.size());
  std::vector<ClusterCloud> clouds(dirs.size());
  std::vector<size_t> todo;
  for (size_t i = 0; i < dirs.size(); ++i) {
    const std::string cached = use_cache ? CachedCloud(dirs[i]) : "";
    auto c = Capture::Load(dirs[i], /*load_images=*/false);
    if (!c.ok()) return std::fprintf(stderr, "pomona growth: %s\n", c.error().c_str()), kExitError;
    caps[i] = std::move(c).value();
    if (!cached.empty()) {
      auto cc = LoadClusterCloud(cached);
      if (!cc.ok()) return std::fprintf(stderr, "pomona growth: %s\n", cc.error().c_str()), kExitError;
      clouds[i] = std::move(cc).value();
    } else if (caps[i].IsScan()) {
      clouds[i] = ClusterFromPly(*caps[i].clouds, dirs[i]);
    } else {
      todo.push_back(i);
    }
  }
  std::shared_ptr<Context> device;  // one per process: extraction and the transformer share it
  if (!todo.empty()) {
    auto ctx = Context::Create();
    if (!ctx.ok()) return std::fprintf(stderr, "pomona: %s\n", ctx.error().c_str()), ExitCodeFor(ctx.error());
    device = *ctx;
    ProgressBar bar(static_cast<long>(todo.size()), "captures");
    for (size_t s = 0; s < todo.size(); s += batch) {
      std::vector<Capture> full;
      std::vector<const Capture*> ptrs;
      for (size_t k = s; k < std::min(todo.size(), s + batch); ++k) {
        auto c = Capture::Load(dirs[todo[k]], /*load_images=*/true);
        if (!c.ok()) return std::fprintf(stderr, "pomona growth: %s\n", c.error().c_str()), kExitError;
        full.push_back(std::move(c).value());
      }
      for (const auto& c : full) ptrs.push_back(&c);
      auto res = CaptureClusters(*ctx, ptrs);
      if (!res.ok()) return std::fprintf(stderr, "pomona growth: %s\n", res.error().c_str()), kExitError;
      for (size_t k = 0; k < full.size(); ++k) clouds[todo[s + k]] = std::move((*res)[k]);
      bar.Update(static_cast<long>(std::min(todo.size(), s + batch)));
    }
    bar.Finish();
  }

  std::vector<GrowthCapture> gc;
  std::vector<const Labels*> labels;
  for (size_t i = 0; i < caps.size(); ++i) {
    gc.push_back({caps[i].name.empty() ? dirs[i] : caps[i].name, caps[i].cluster_id, caps[i].tag_id, caps[i].date, &clouds[i]});
    labels.push_back(caps[i].labels ? &*caps[i].labels : nullptr);
  }
  AssociatorOptions ao;
  ao.method = args.get("--method", "transformer");
  ao.model = args.get("--model");
  ao.params = args.get("--params");
  auto method = MakeAssociator(ao, device);
  if (!method.ok()) return std::fprintf(stderr, "pomona growth: %s\n", method.error().c_str()), ExitCodeFor(method.error());
  auto rep = AnalyseGrowth(gc, labels, **method, go);
  if (!rep.ok()) return std::fprintf(stderr, "pomona growth: %s\n", rep.error().c_str()), kExitError;

  if (args.has("--csv")) {
    auto st = WriteFileAtomic(args.get("--csv"), Csv(*rep));
    if (!st.ok()) return std::fprintf(stderr, "pomona growth: %s\n", st.error().c_str()), kExitError;
  }
  if (args.has("--plot")) {
    std::vector<uchar> png;
    if (!cv::imencode(".png", Plot(*rep), png))
      return std::fprintf(stderr, "pomona growth: %s: cannot encode PNG\n", args.get("--plot").c_str()), kExitError;
    auto st = WriteFileAtomic(args.get("--plot"), std::string(png.begin(), png.end()));
    if (!st.ok()) return std::fprintf(stderr, "pomona growth: %s\n", st.error().c_str()), kExitError;
  }
  if (args.has("--json")) {
    std::printf("%s\n", Json(*rep, (*method)->name(), go).dump(2).c_str());
    return kExitOk;
  }
  for (const auto& n : rep->notes) std::fprintf(stderr, "note: %s\n", n.c_str());
  for (size_t k = 0; k < rep->clusters.size(); ++k) {
    const ClusterSeries& c = rep->clusters[k];
    std::printf("%s (tag %s, %s): %zu dates\n", c.cluster.c_str(), c.tag_id >= 0 ? std::to_string(c.tag_id).c_str() : "none",
                ToString(c.source), c.dates.size());
    for (const FruitletRecord& f : rep->fruitlets) {
      if (f.cluster != k) continue;
      std::printf("  fruitlet %2d:", f.fruitlet);
      for (const FruitletDate& d : f.dates)
        std::printf(" %s %s", c.dates[d.date].substr(5).c_str(), d.diameter_mm ? Fmt(*d.diameter_mm, 1).c_str() : "-");
      std::printf("  | %s mm/day  %s\n", f.rate_mm_per_day ? Fmt(*f.rate_mm_per_day, 2).c_str() : "-", ToString(f.fate));
    }
  }
  for (const SampleSummary& s : rep->samples)
    std::printf("sample %s: fastest %d at %.2f mm/day, %d of %d persist (fruit set %.0f%%)\n", s.key.c_str(),
                s.result.top, s.result.reference_rate, s.result.persist, s.result.rated, 100 * s.result.fruit_set);
  std::printf("predicted fruit set: %d of %d rated fruitlets persist (%.1f%%)\n", rep->persist, rep->rated,
              100 * rep->fruit_set);
  if (rep->truth.available)
    std::printf("truth: median |diameter error| %.2f mm over %d dates; prediction agrees for %d of %d rated fruitlets\n",
                rep->truth.median_abs_error_mm, rep->truth.dates_measured, rep->truth.fruitlets_agree,
                rep->truth.fruitlets_rated);
  return kExitOk;
}

}  // namespace
}  // namespace pomona::cli

POMONA_COMMAND("growth", "fruitlet tracks over days: diameters, growth rates, drop / persist and fruit set (CSV, plot)",
               pomona::cli::Growth);
