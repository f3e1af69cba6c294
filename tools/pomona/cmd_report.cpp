// pomona report --store SEASON.db --out DIR [--captures DATASET]
// pomona report DATASET --results RESULTS.jsonl --out DIR
// The season as a static site growers open from the disk (pipeline/report/season_site.h):
// from a season store written by `pomona track` (its persistent fruitlets), or from a dataset
// and the results of a `pomona batch` run over it (the batch's matches chained into tracks as
// `pomona growth` chains them; no association runs). Thumbnails come from the capture folders
// (the dataset, or --captures for a store) and, where a folder is absent, from the clouds.
#include <cstdio>
#include <memory>
#include <utility>

#include "pipeline/assoc/dataset_clouds.h"
#include "pipeline/growth/growth.h"
#include "pipeline/report/batch_results.h"
#include "pipeline/report/season_site.h"
#include "pipeline/track/store_tracks.h"
#include "tools/pomona/args.h"
#include "tools/pomona/command.h"
#include "tools/pomona/extract_missing.h"

namespace pomona::cli {
namespace {

const char* kUsage =
    "usage: pomona report --store SEASON.db --out DIR [--captures DATASET]\n"
    "       pomona report DATASET --results RESULTS.jsonl --out DIR\n"
    "  writes DIR/index.html (season overview, clusters, every fruitlet and its fate) and a page per\n"
    "  cluster (captures by date with fruitlet ids, matches between consecutive dates, diameter\n"
    "  curves with fitted growth rates); the folder opens from the disk and loads nothing else\n"
    "  --captures: the capture folders of the store's captures, for image thumbnails\n";

int Fails(const std::string& line, int code = kExitError) {
  std::fprintf(stderr, "pomona report: %s\n", line.c_str());
  return code;
}

int Report(const std::vector<std::string>& argv) {
  Args args(argv, {"--store", "--out", "--captures", "--results"}, {});
  if (args.has("--help")) return std::printf("%s", kUsage), 0;
  const bool from_store = args.has("--store");
  if (!args.ok() || !args.has("--out") || (from_store ? !args.positional().empty() || args.has("--results")
                                                      : args.positional().size() != 1 || !args.has("--results"))) {
    std::fprintf(stderr, "pomona report: %s\n%s",
                 !args.ok() ? args.error().c_str()
                 : !args.has("--out") ? "expected --out DIR"
                                      : "give --store SEASON.db, or one DATASET with --results RESULTS.jsonl",
                 kUsage);
    return kExitUsage;
  }
  const std::string out = args.get("--out");
  SeasonSiteInput in;

  if (from_store) {
    const std::string path = args.get("--store");
    auto season = ReadSeason(path);
    if (!season.ok()) return Fails(season.error());
    const std::vector<const Labels*> none(season->captures.size(), nullptr);
    auto rep = GrowthFromTracks(season->captures, none, season->clusters, season->tracks);
    if (!rep.ok()) return Fails(rep.error());
    in.report = &*rep;
    in.source = "the season store " + path;
    in.captures_dir = args.get("--captures");
    in.scores = season->scores;
    if (auto st = WriteSeasonSite(in, out); !st.ok()) return Fails(st.error());
    std::fprintf(stderr, "pomona report: %zu clusters, %zu fruitlets -> %s/index.html\n", rep->clusters.size(),
                 rep->fruitlets.size(), out.c_str());
    return kExitOk;
  }

  auto ds = Dataset::Load(args.positional()[0]);
  if (!ds.ok()) return Fails(ds.error());
  auto results = BatchResults::Load(args.get("--results"));
  if (!results.ok()) return Fails(results.error());
  // Every capture's cloud, extracted into DATASET/clouds first where batch has not.
  std::shared_ptr<Context> ctx;
  if (auto err = ExtractClouds(*ds, CapturesToExtract(*ds, ds->captures, false), ctx); !err.empty()) return Fails(err);
  std::vector<Capture> caps(ds->captures.size());
  std::vector<ClusterCloud> clouds(ds->captures.size());
  std::vector<GrowthCapture> gc;
  for (size_t i = 0; i < ds->captures.size(); ++i) {
    auto c = ds->LoadCapture(ds->captures[i], /*load_images=*/false);
    if (!c.ok()) return Fails(c.error());
    caps[i] = std::move(c).value();
    auto cc = LoadCaptureClouds(*ds, ds->captures[i]);
    if (!cc.ok()) return Fails(cc.error());
    clouds[i] = std::move(cc).value();
    (*results)->Name(&clouds[i], ds->captures[i], caps[i].date);
  }
  for (size_t i = 0; i < caps.size(); ++i)
    gc.push_back({ds->captures[i], caps[i].cluster_id, caps[i].tag_id, caps[i].date, &clouds[i]});
  const std::vector<const Labels*> none(gc.size(), nullptr);
  auto rep = AnalyseGrowth(gc, none, **results);
  if (!rep.ok()) return Fails(rep.error());
  // Each date's score: the batch match that joined it to the fruitlet's previous date.
  for (const FruitletRecord& r : rep->fruitlets)
    for (size_t k = 1; k < r.dates.size(); ++k)
      if (auto sc = (*results)->Score(gc[r.dates[k - 1].capture].name, gc[r.dates[k].capture].name,
                                      r.dates[k - 1].detection, r.dates[k].detection))
        in.scores[{r.dates[k].capture, r.dates[k].detection}] = *sc;
  in.report = &*rep;
  in.source = "the dataset " + ds->dir + " and the batch results " + args.get("--results") + " (" +
              (*results)->name() + ")";
  in.captures_dir = ds->dir;
  if (auto st = WriteSeasonSite(in, out); !st.ok()) return Fails(st.error());
  if ((*results)->missing())
    std::fprintf(stderr, "note: %zu cross-day links have no line in %s (batch ran other pairs): they match nothing\n",
                 (*results)->missing(), args.get("--results").c_str());
  std::fprintf(stderr, "pomona report: %zu clusters, %zu fruitlets from %zu result lines -> %s/index.html\n",
               rep->clusters.size(), rep->fruitlets.size(), (*results)->size(), out.c_str());
  return kExitOk;
}

}  // namespace
}  // namespace pomona::cli

POMONA_COMMAND("report", "the season as a static site (overview, a page per cluster, every fruitlet's fate)",
               pomona::cli::Report);
