// pomona growth CAPTURE... [--method icp|transformer|desc] [--csv OUT.csv] [--plot OUT.png] [--json]
// pomona growth --store SEASON.db [--csv OUT.csv] [--plot OUT.png] [--json]
// Fruitlet growth over days and the fruitlet growth rate model's prediction: captures of one
// or many clusters (told apart by their AprilTag) are chained into per-fruitlet tracks, each
// fruitlet's diameter is measured per date from its cloud (pipeline/growth/diameter.h), its
// growth rate fitted, and it is predicted to drop or persist (pipeline/growth/fruit_set.h).
// A CAPTURE argument that is a dataset folder (no capture.json, capture folders inside) stands
// for all its captures. Clouds already extracted by `pomona extract-dataset` (the capture's
// ../clouds/<name>.ply) are used unless --no-cache; other image captures are extracted on the
// device. With labels.json, --json also reports the check against the truth. With --store, the
// tracks are the persistent fruitlets of a season store written by `pomona track` (no
// association runs; the clouds come from the store).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "pipeline/methods/methods.h"
#include "pipeline/assoc/capture_cluster.h"
#include "pipeline/growth/growth.h"
#include "pipeline/growth/growth_inputs.h"
#include "pipeline/growth/growth_plot.h"
#include "pipeline/growth/growth_report.h"
#include "pipeline/track/store_tracks.h"
#include "tools/pomona/args.h"
#include "tools/pomona/command.h"
#include "tools/pomona/progress.h"

namespace pomona::cli {
namespace {

const char* kUsage =
    "usage: pomona growth CAPTURE... [--method icp|transformer|desc] [--csv OUT.csv] [--plot OUT.png] [--json]\n"
    "       pomona growth --store SEASON.db [--csv OUT.csv] [--plot OUT.png] [--json] [--sample ...] [--fit ...]\n"
    "                     [--sample dates|cluster|all] [--fit sphere|silhouette] [--top-fraction F]\n"
    "                     [--model F.safetensors] [--params F.json] [--batch N] [--no-cache]\n"
    "  CAPTURE: a capture folder, or a dataset folder standing for all its captures\n"
    "  --csv: cluster,tag_id,fruitlet,date,diameter_mm,growth_mm_per_day,prediction (one row per fruitlet and date)\n"
    "  --sample: which fruitlets the fastest-growing reference is taken over (default: clusters measured on the same dates)\n";

int Growth(const std::vector<std::string>& argv) {
  Args args(argv,
            {"--method", "--csv", "--plot", "--sample", "--fit", "--top-fraction", "--model", "--params", "--batch",
             "--store"},
            {"--json", "--no-cache"});
  if (args.has("--help")) return std::printf("%s", kUsage), 0;
  const bool from_store = args.has("--store");
  if (!args.ok() || args.positional().empty() != from_store) {
    std::fprintf(stderr, "pomona growth: %s\n%s",
                 !args.ok() ? args.error().c_str()
                 : from_store ? "give CAPTURE folders or --store, not both"
                              : "expected at least one CAPTURE (or --store SEASON.db)",
                 kUsage);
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
  auto report = [&](const GrowthReport& rep, const std::string& method) {
    if (args.has("--csv")) {
      auto st = WriteGrowthCsv(args.get("--csv"), rep);
      if (!st.ok()) return std::fprintf(stderr, "pomona growth: %s\n", st.error().c_str()), kExitError;
    }
    if (args.has("--plot")) {
      auto st = WriteGrowthPlot(args.get("--plot"), rep);
      if (!st.ok()) return std::fprintf(stderr, "pomona growth: %s\n", st.error().c_str()), kExitError;
    }
    if (args.has("--json")) {
      std::printf("%s\n", GrowthJson(rep, method, go).dump(2).c_str());
      return kExitOk;
    }
    for (const auto& n : rep.notes) std::fprintf(stderr, "note: %s\n", n.c_str());
    std::fputs(GrowthSummary(rep).c_str(), stdout);
    return kExitOk;
  };
  if (from_store) {
    auto season = ReadSeason(args.get("--store"));
    if (!season.ok()) return std::fprintf(stderr, "pomona growth: %s\n", season.error().c_str()), kExitError;
    const std::vector<const Labels*> none(season->captures.size(), nullptr);
    auto rep = GrowthFromTracks(season->captures, none, season->clusters, season->tracks, go);
    if (!rep.ok()) return std::fprintf(stderr, "pomona growth: %s\n", rep.error().c_str()), kExitError;
    return report(*rep, "season store");
  }
  const auto batch_opt = args.integer("--batch", 4, 1);
  if (!batch_opt.ok()) return std::fprintf(stderr, "pomona growth: %s\n", batch_opt.error().c_str()), kExitUsage;
  const int batch = static_cast<int>(*batch_opt);
  const bool use_cache = !args.has("--no-cache");
  const std::vector<std::string> dirs = ExpandCaptureFolders(args.positional());

  // Metadata and labels of every capture; clouds from the cache or extracted in batches.
  std::vector<Capture> caps(dirs.size());
  std::vector<ClusterCloud> clouds(dirs.size());
  std::vector<size_t> todo;
  for (size_t i = 0; i < dirs.size(); ++i) {
    const std::string cached = use_cache ? CachedCapturePly(dirs[i]) : "";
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
    if (!ctx.ok()) return std::fprintf(stderr, "pomona: %s\n", ctx.error().c_str()), ExitCodeFor(ctx.code());
    device = *ctx;
    ProgressBar bar(static_cast<long>(todo.size()), "captures");
    for (size_t s = 0; s < todo.size(); s += batch) {
      std::vector<Capture> full;
      std::vector<const Capture*> ptrs;
      for (size_t k = s; k < std::min(todo.size(), s + batch); ++k) {
        auto c = Capture::Load(dirs[todo[k]], CaptureFiles::ForExtraction());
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
  ao.scans = !caps.empty() && std::all_of(caps.begin(), caps.end(), [](const Capture& c) { return c.IsScan(); });
  auto method = MakeAssociator(ao, device);
  if (!method.ok()) return std::fprintf(stderr, "pomona growth: %s\n", method.error().c_str()), ExitCodeFor(method.code());
  auto rep = AnalyseGrowth(gc, labels, **method, go);
  if (!rep.ok()) return std::fprintf(stderr, "pomona growth: %s\n", rep.error().c_str()), kExitError;

  return report(*rep, (*method)->name());
}

}  // namespace
}  // namespace pomona::cli

POMONA_COMMAND("growth", "fruitlet tracks over days: diameters, growth rates, drop / persist and fruit set (CSV, plot)",
               pomona::cli::Growth);
