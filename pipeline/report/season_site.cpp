#include "pipeline/report/season_site.h"

#include <algorithm>
#include <filesystem>
#include <set>

#include "pipeline/capture/file_util.h"
#include "pipeline/report/diameter_chart.h"
#include "pipeline/report/html.h"
#include "pipeline/report/thumbnail.h"
#include "pipeline/track/store.h"

namespace pomona {
namespace fs = std::filesystem;
using html::Escape;
using html::Num;

std::string SiteClusterKey(const ClusterSeries& c) { return SeasonStore::ClusterKey(c.tag_id, c.cluster); }

namespace {

std::string ClusterPage(size_t k) { return "cluster-" + std::to_string(k + 1) + ".html"; }

std::string FateCell(Fate f) { return std::string("<td class=\"k ") + ToString(f) + "\">" + ToString(f) + "</td>"; }

std::optional<double> FirstDiameter(const FruitletRecord& r) {
  for (const auto& d : r.dates)
    if (d.diameter_mm) return d.diameter_mm;
  return std::nullopt;
}
std::optional<double> LastDiameter(const FruitletRecord& r) {
  for (auto it = r.dates.rbegin(); it != r.dates.rend(); ++it)
    if (it->diameter_mm) return it->diameter_mm;
  return std::nullopt;
}
bool Measured(const FruitletRecord& r) { return FirstDiameter(r).has_value(); }

// A fruitlet's row in both fruitlet tables: number, first and last date, dates seen, first and
// last diameter, growth rate, fate.
std::string FruitletCells(const FruitletRecord& r, const ClusterSeries& c) {
  return "<td>" + std::to_string(r.fruitlet) + "</td><td class=\"k\">" +
         (r.dates.empty() ? "" : Escape(c.dates[r.dates.front().date])) + "</td><td class=\"k\">" +
         (r.dates.empty() ? "" : Escape(c.dates[r.dates.back().date])) + "</td><td>" + std::to_string(r.dates.size()) +
         "</td><td>" + Num(FirstDiameter(r)) + "</td><td>" + Num(LastDiameter(r)) + "</td><td>" +
         Num(r.rate_mm_per_day, 2) + "</td>" + FateCell(r.fate);
}

struct ClusterView {
  std::vector<size_t> fruitlets;  // into report.fruitlets
  int persist = 0, drop = 0, vanished = 0, captures = 0;
  double rate_sum = 0;
  int rated = 0;
};

// Whether the fruitlet was last seen before its cluster's last date.
bool Vanished(const FruitletRecord& r, const ClusterSeries& c) {
  return !r.dates.empty() && r.dates.back().date + 1 < int(c.dates.size());
}

std::string Nav(const std::string& source) {
  return "<nav><a href=\"index.html\">season overview</a><a href=\"index.html#fruitlets\">every fruitlet</a></nav>\n"
         "<p class=\"source\">From " + Escape(source) + ".</p>\n";
}

std::string IndexPage(const SeasonSiteInput& in, const std::vector<ClusterView>& views) {
  const GrowthReport& rep = *in.report;
  std::set<std::string> dates;
  size_t captures = 0;
  for (const auto& c : rep.clusters) {
    dates.insert(c.dates.begin(), c.dates.end());
    for (const auto& s : c.shots) captures += s.size();
  }
  int measured = 0, drop = 0, vanished = 0;
  for (const auto& r : rep.fruitlets) measured += Measured(r), drop += r.fate == Fate::kDrop;
  for (const auto& v : views) vanished += v.vanished;
  std::string b = "<h1>Season report</h1>\n" + Nav(in.source);
  b += "<h2>Season overview</h2>\n<dl class=\"overview\" id=\"overview\">";
  auto row = [&](const std::string& k, const std::string& v, const std::string& id) {
    b += "<dt>" + k + "</dt><dd id=\"" + id + "\">" + v + "</dd>";
  };
  row("clusters", std::to_string(rep.clusters.size()), "clusters");
  row("dates", std::to_string(dates.size()) +
                   (dates.empty() ? std::string() : " (" + *dates.begin() + " to " + *dates.rbegin() + ")"),
      "dates");
  row("captures", std::to_string(captures), "captures");
  row("fruitlets tracked", std::to_string(rep.fruitlets.size()), "fruitlets");
  row("fruitlets with a measured diameter", std::to_string(measured), "measured");
  row("rated (a growth rate over at least two dates)", std::to_string(rep.rated), "rated");
  row("predicted to persist", std::to_string(rep.persist), "persist");
  row("predicted to drop", std::to_string(drop), "drop");
  row("fruit set (persist / rated)", rep.rated ? Num(100.0 * rep.fruit_set, 1) + " %" : "&ndash;", "fruit-set");
  row("drop rate (drop / rated)", rep.rated ? Num(100.0 * drop / rep.rated, 1) + " %" : "&ndash;", "drop-rate");
  row("last seen before their cluster's last date", std::to_string(vanished), "vanished");
  b += "</dl>\n<p>Fate is the fruitlet growth rate model's prediction: a fruitlet persists when it grows at "
       "least a set fraction of its sample's fastest-growing fruitlets' rate.</p>\n";

  b += "<h2>Clusters</h2>\n<table id=\"clusters-table\"><tr><th class=\"k\">cluster</th><th>dates</th><th>captures</th>"
       "<th>fruitlets</th><th>persist</th><th>drop</th><th>mean rate (mm/day)</th></tr>\n";
  for (size_t k = 0; k < rep.clusters.size(); ++k) {
    const auto& c = rep.clusters[k];
    const auto& v = views[k];
    b += "<tr class=\"cluster\" data-key=\"" + Escape(SiteClusterKey(c)) + "\"><td class=\"k\"><a href=\"" +
         ClusterPage(k) + "\">" + Escape(SiteClusterKey(c)) + "</a></td><td>" + std::to_string(c.dates.size()) +
         "</td><td>" + std::to_string(v.captures) + "</td><td class=\"fruitlet-count\">" +
         std::to_string(v.fruitlets.size()) + "</td><td>" + std::to_string(v.persist) + "</td><td>" +
         std::to_string(v.drop) + "</td><td>" +
         (v.rated ? Num(v.rate_sum / v.rated, 2) : std::string("&ndash;")) + "</td></tr>\n";
  }
  b += "</table>\n";

  b += "<h2 id=\"fruitlets\">Every fruitlet</h2>\n<table id=\"fruitlets-table\"><tr><th class=\"k\">cluster</th>"
       "<th>fruitlet</th><th class=\"k\">first seen</th><th class=\"k\">last seen</th><th>dates seen</th>"
       "<th>first diameter (mm)</th><th>last diameter (mm)</th><th>growth (mm/day)</th><th class=\"k\">fate</th></tr>\n";
  for (size_t k = 0; k < rep.clusters.size(); ++k)
    for (size_t i : views[k].fruitlets) {
      const FruitletRecord& r = rep.fruitlets[i];
      const auto& c = rep.clusters[k];
      b += "<tr><td class=\"k\"><a href=\"" + ClusterPage(k) + "\">" + Escape(SiteClusterKey(c)) + "</a></td>" +
           FruitletCells(r, c) + "</tr>\n";
    }
  return html::Page("Season report", b + "</table>\n");
}

// mask id -> fruitlet number, for one capture.
std::map<int, std::string> CaptureLabels(const GrowthReport& rep, const std::vector<size_t>& fruitlets, size_t capture) {
  std::map<int, std::string> m;
  for (size_t i : fruitlets)
    for (const TrackPoint& p : rep.fruitlets[i].track.points)
      if (p.capture == capture) m[p.detection] = std::to_string(rep.fruitlets[i].fruitlet);
  return m;
}

Result<std::string> ClusterPageHtml(const SeasonSiteInput& in, size_t k, const ClusterView& v, const fs::path& dir) {
  const GrowthReport& rep = *in.report;
  const ClusterSeries& c = rep.clusters[k];
  const std::string key = SiteClusterKey(c);
  int measured = 0;
  for (size_t i : v.fruitlets) measured += Measured(rep.fruitlets[i]);
  std::string b = "<h1 class=\"cluster-key\">" + Escape(key) + "</h1>\n" + Nav(in.source);
  b += "<p id=\"cluster-summary\"><span id=\"fruitlet-count\">" + std::to_string(v.fruitlets.size()) +
       "</span> fruitlets tracked (<span id=\"measured-count\">" + std::to_string(measured) +
       "</span> with a measured diameter) over " + std::to_string(c.dates.size()) + " dates and " +
       std::to_string(v.captures) + " captures; " + std::to_string(v.persist) + " predicted to persist, " +
       std::to_string(v.drop) + " to drop.</p>\n";

  b += "<h2>Diameters</h2>\n<p>One curve per fruitlet with a measured diameter, its fitted growth rate dashed; "
       "green: persists, red: drops, grey: not rated.</p>\n" + DiameterChartSvg(rep, v.fruitlets) + "\n";

  b += "<h2>Captures by date</h2>\n";
  for (size_t d = 0; d < c.dates.size(); ++d) {
    b += "<h3>" + Escape(c.dates[d]) + "</h3>\n<div class=\"shots\">";
    for (size_t s = 0; s < c.shots[d].size(); ++s) {
      const size_t ci = c.shots[d][s];
      const std::string& name = rep.captures[ci].name;
      const auto labels = CaptureLabels(rep, v.fruitlets, ci);
      b += "<figure class=\"shot\">";
      const fs::path folder = in.captures_dir.empty() ? fs::path() : fs::path(in.captures_dir) / name;
      if (!folder.empty() && fs::exists(folder / "left.png")) {
        const std::string file = "thumbs/" + std::to_string(ci) + ".jpg";
        POMONA_TRY(WriteCaptureThumbnail(folder.string(), labels, (dir / file).string()));
        b += "<img src=\"" + file + "\" alt=\"" + Escape(name) + " with its fruitlets' ids\">";
      } else if (rep.captures[ci].cloud) {
        b += CloudThumbnailSvg(*rep.captures[ci].cloud, labels);
      }
      b += "<figcaption>" + Escape(name) + (s == 0 ? " (primary)" : "") + ": " + std::to_string(labels.size()) +
           " fruitlets</figcaption></figure>";
    }
    b += "</div>\n";
  }

  b += "<h2>Matches between consecutive dates</h2>\n";
  for (size_t d = 0; d + 1 < c.dates.size(); ++d) {
    std::string rows, fresh, gone;
    for (size_t i : v.fruitlets) {
      const FruitletRecord& r = rep.fruitlets[i];
      const FruitletDate *fa = nullptr, *fb = nullptr;
      for (const auto& x : r.dates) {
        if (x.date == int(d)) fa = &x;
        if (x.date == int(d) + 1) fb = &x;
      }
      const std::string id = std::to_string(r.fruitlet);
      if (fa && fb) {
        auto sc = in.scores.find({fb->capture, fb->detection});
        rows += "<tr class=\"match\"><td>" + id + "</td><td class=\"k\">" + Escape(rep.captures[fa->capture].name) +
                " mask " + std::to_string(fa->detection) + "</td><td class=\"k\">" +
                Escape(rep.captures[fb->capture].name) + " mask " + std::to_string(fb->detection) + "</td><td>" +
                (sc == in.scores.end() ? std::string("&ndash;") : Num(sc->second, 3)) + "</td></tr>\n";
      } else if (fb && !r.dates.empty() && r.dates.front().date == int(d) + 1) {
        fresh += (fresh.empty() ? "" : ", ") + id;
      } else if (fa && !fb) {
        gone += (gone.empty() ? "" : ", ") + id;
      }
    }
    b += "<h3>" + Escape(c.dates[d]) + " &rarr; " + Escape(c.dates[d + 1]) + "</h3>\n";
    b += "<table class=\"matches\"><tr><th>fruitlet</th><th class=\"k\">earlier</th><th class=\"k\">later</th>"
         "<th>score</th></tr>\n" + rows + "</table>\n";
    b += "<p>First seen on " + Escape(c.dates[d + 1]) + ": " + (fresh.empty() ? "none" : fresh) + ". Not seen on " +
         Escape(c.dates[d + 1]) + ": " + (gone.empty() ? "none" : gone) + ".</p>\n";
  }

  b += "<h2>Fruitlets</h2>\n<table class=\"cluster-fruitlets\"><tr><th>fruitlet</th><th class=\"k\">first seen</th>"
       "<th class=\"k\">last seen</th><th>dates seen</th><th>first diameter (mm)</th><th>last diameter (mm)</th>"
       "<th>growth (mm/day)</th><th class=\"k\">fate</th></tr>\n";
  for (size_t i : v.fruitlets) {
    const FruitletRecord& r = rep.fruitlets[i];
    b += "<tr>" + FruitletCells(r, c) + "</tr>\n";
  }
  return html::Page(key + ": season report", b + "</table>\n");
}

}  // namespace

Status WriteSeasonSite(const SeasonSiteInput& in, const std::string& out_dir) {
  const GrowthReport& rep = *in.report;
  std::vector<ClusterView> views(rep.clusters.size());
  for (size_t i = 0; i < rep.fruitlets.size(); ++i) {
    const FruitletRecord& r = rep.fruitlets[i];
    if (r.cluster >= views.size()) return Fail("season report: fruitlet of a cluster that is not in the season");
    ClusterView& v = views[r.cluster];
    v.fruitlets.push_back(i);
    v.persist += r.fate == Fate::kPersist, v.drop += r.fate == Fate::kDrop;
    v.vanished += Vanished(r, rep.clusters[r.cluster]);
    if (r.rate_mm_per_day) v.rate_sum += *r.rate_mm_per_day, ++v.rated;
  }
  for (size_t k = 0; k < rep.clusters.size(); ++k)
    for (const auto& s : rep.clusters[k].shots) views[k].captures += int(s.size());

  const fs::path target = fs::absolute(out_dir);
  const fs::path tmp = TempSibling(target.string());
  std::error_code ec;
  fs::create_directories(tmp / "thumbs", ec);
  if (ec) return Fail(target.string() + ": cannot create the report folder: " + ec.message());
  auto write = [&]() -> Status {
    POMONA_TRY(WriteFileAtomic((tmp / "index.html").string(), IndexPage(in, views)));
    for (size_t k = 0; k < rep.clusters.size(); ++k) {
      POMONA_ASSIGN(std::string page, ClusterPageHtml(in, k, views[k], tmp));
      POMONA_TRY(WriteFileAtomic((tmp / ClusterPage(k)).string(), page));
    }
    return {};
  };
  if (Status st = write(); !st.ok()) {
    fs::remove_all(tmp, ec);
    return st;
  }
  // Swap the finished folder in: the old report (if any) stays whole until the new one is.
  const fs::path old = TempSibling(target.string());
  if (fs::exists(target)) {
    fs::rename(target, old, ec);
    if (ec) return fs::remove_all(tmp, ec), Fail(target.string() + ": cannot move the old report aside: " + ec.message());
  }
  fs::rename(tmp, target, ec);
  if (ec) return Fail(target.string() + ": cannot rename the new report into place: " + ec.message());
  fs::remove_all(old, ec);
  return {};
}

}  // namespace pomona
