// `pomona report` in a real headless browser (Debian's chromium): the season site of a
// 10-cluster synthetic orchard tracked into a store. Every page loads with no console message
// and no request beyond its own folder (chromium's net log: every request the page starts is
// refused by the test), a screenshot is not blank, the overview's DOM holds each cluster's key
// and fruitlet count as the store has them, and each cluster page draws one diameter curve per
// fruitlet the store measured. Without chromium the test skips, unless peers are required
// (ctest: POMONA_REQUIRE_PEERS), where it fails.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <set>

#include "pipeline/track/store.h"
#include "tests/cli_run.h"
#include "tests/harness.h"

namespace pomona::test {
namespace {

namespace fs = std::filesystem;

struct Browsed {
  int code = 0;
  std::string dom, log;
  std::vector<std::string> page_requests;  // URLs a page (not the browser itself) asked the network for
};

const char* kChromium = "/usr/bin/chromium";

// One headless chromium run over file://page: its DOM after load (or a screenshot), its log
// and the requests of its net log that the page initiated.
Browsed Browse(const fs::path& page, const fs::path& scratch, const std::string& screenshot = "") {
  const fs::path net = scratch / "net.json", dom = scratch / "dom.html", log = scratch / "log.txt";
  fs::remove(net);
  const std::string what = screenshot.empty() ? "--dump-dom" : "--screenshot=" + screenshot + " --window-size=1200,1600";
  const std::string cmd = std::string("timeout 120 ") + kChromium +
                          " --headless --no-sandbox --disable-gpu --no-first-run --disable-extensions "
                          "--disable-background-networking --user-data-dir=" + (scratch / "profile").string() +
                          " --enable-logging=stderr --v=0 --log-net-log=" + net.string() + " " + what + " file://" +
                          page.string() + " > " + dom.string() + " 2> " + log.string();
  Browsed b;
  b.code = Sh(cmd);
  b.dom = Slurp(dom.string());
  b.log = Slurp(log.string());
  const auto j = nlohmann::json::parse(Slurp(net.string()), nullptr, false);
  if (j.is_object() && j.contains("events"))
    for (const auto& e : j["events"]) {
      if (!e.contains("params") || !e["params"].is_object()) continue;
      const auto& p = e["params"];
      // Requests the browser makes for itself (updates, time) carry no origin.
      if (p.contains("url") && p.contains("initiator") && p["initiator"] != "not an origin")
        b.page_requests.push_back(p["url"].get<std::string>());
    }
  else
    b.page_requests.push_back("(no net log: " + net.string() + ")");
  return b;
}

std::vector<std::string> ConsoleLines(const std::string& log) {
  std::vector<std::string> out;
  std::istringstream in(log);
  for (std::string line; std::getline(in, line);)
    if (line.find(":CONSOLE") != std::string::npos) out.push_back(line);
  return out;
}

struct StoreCluster {
  std::string key;
  std::set<int64_t> fruitlets, measured;
};

std::vector<StoreCluster> ReadStore(const std::string& path) {
  std::vector<StoreCluster> out;
  auto s = SeasonStore::Open(path);
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error());
  if (!s.ok()) return out;
  const auto clusters = (*s)->Clusters().value();
  for (const auto& c : clusters) {
    StoreCluster sc{c.key, {}, {}};
    const auto captures = (*s)->Captures(c.id).value();
    for (const auto& cap : captures) {
      const auto observations = (*s)->Observations(cap.id, false).value();
      for (const auto& o : observations) {
        if (o.fruitlet <= 0) continue;
        sc.fruitlets.insert(o.fruitlet);
        if (o.diameter_mm) sc.measured.insert(o.fruitlet);
      }
    }
    out.push_back(sc);
  }
  return out;
}

// Every src= / href= in the page names a file inside the site (or is a fragment / data: URL).
void ExpectLocalReferences(const fs::path& site, const fs::path& page) {
  const std::string html = Slurp(page.string());
  EXPECT_EQ(html.find("://"), std::string::npos) << page << " names an absolute URL";
  static const std::regex ref(R"re((?:src|href)="([^"]*)")re");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), ref); it != std::sregex_iterator(); ++it) {
    std::string target = (*it)[1];
    if (target.rfind("data:", 0) == 0 || target.rfind("#", 0) == 0) continue;
    target = target.substr(0, target.find('#'));
    EXPECT_TRUE(fs::is_regular_file(site / target)) << page << " refers to " << target << ", not in the site";
  }
}

TEST(Report, SeasonSiteLoadsInAHeadlessBrowser) {
  if (!fs::exists(kChromium)) {
    if (PeersRequired()) FAIL() << kChromium << " is missing (tools/install-deps.sh installs it)";
    GTEST_SKIP() << kChromium << " is missing";
  }
  const std::string dir = TempDir("pomona_report_", "site");
  const std::string ds = dir + "/ds", store = dir + "/season.db", site = dir + "/site";
  const std::string seed = std::to_string(FreshSeed() % 100000);
  ASSERT_EQ(RunCli("synth --out " + ds + " --clusters 10 --seed " + seed, "> /dev/null 2>&1",
                   "POMONA_DEVICE=cpu-native").code, 0) << "seed " << seed;
  ASSERT_EQ(RunCli("track --store " + store + " " + ds, "> /dev/null 2>&1", "POMONA_DEVICE=cpu-native").code, 0);
  const auto made = RunCli("report --store " + store + " --out " + site + " --captures " + ds);
  ASSERT_EQ(made.code, 0) << made.out;

  const auto clusters = ReadStore(store);
  ASSERT_EQ(clusters.size(), 10u) << "seed " << seed;
  const fs::path scratch = dir + "/browser";
  fs::create_directories(scratch);

  // The overview: loads cleanly, names every cluster with its fruitlet count, links its page.
  const Browsed index = Browse(fs::path(site) / "index.html", scratch);
  ASSERT_EQ(index.code, 0) << index.log;
  EXPECT_EQ(ConsoleLines(index.log), std::vector<std::string>{});
  EXPECT_EQ(index.page_requests, std::vector<std::string>{});
  std::map<std::string, std::string> page_of;
  for (const auto& c : clusters) {
    // The cluster's row: <tr class="cluster" data-key="KEY">...<a href="PAGE">KEY</a>...
    // <td class="fruitlet-count">N</td>...</tr> (plain searches: std::regex overflows on a page).
    const size_t at = index.dom.find("<tr class=\"cluster\" data-key=\"" + c.key + "\">");
    ASSERT_NE(at, std::string::npos) << "the overview has no row for " << c.key;
    const std::string tr = index.dom.substr(at, index.dom.find("</tr>", at) - at);
    const std::string href = "<a href=\"", count = "<td class=\"fruitlet-count\">";
    const size_t h = tr.find(href), n = tr.find(count);
    ASSERT_TRUE(h != std::string::npos && n != std::string::npos) << tr;
    const std::string page = tr.substr(h + href.size(), tr.find('"', h + href.size()) - h - href.size());
    EXPECT_NE(tr.find("\">" + c.key + "</a>"), std::string::npos) << tr;
    EXPECT_EQ(std::stoul(tr.substr(n + count.size())), c.fruitlets.size()) << c.key;
    page_of[c.key] = page;
  }
  ExpectLocalReferences(site, fs::path(site) / "index.html");

  // Each cluster page: its key, its fruitlet count, one curve per measured fruitlet.
  for (const auto& c : clusters) {
    SCOPED_TRACE(c.key);
    const fs::path page = fs::path(site) / page_of[c.key];
    const Browsed b = Browse(page, scratch);
    ASSERT_EQ(b.code, 0) << b.log;
    EXPECT_EQ(ConsoleLines(b.log), std::vector<std::string>{});
    EXPECT_EQ(b.page_requests, std::vector<std::string>{});
    EXPECT_NE(b.dom.find("<h1 class=\"cluster-key\">" + c.key + "</h1>"), std::string::npos);
    EXPECT_NE(b.dom.find("<span id=\"fruitlet-count\">" + std::to_string(c.fruitlets.size()) + "</span>"),
              std::string::npos);
    size_t curves = 0;
    for (size_t at = 0; (at = b.dom.find("<polyline class=\"diameter-curve\"", at)) != std::string::npos; ++at) ++curves;
    EXPECT_EQ(curves, c.measured.size());
    ExpectLocalReferences(site, page);
  }

  // From the dataset and a batch run over it: every cluster named, pages load cleanly.
  ASSERT_EQ(RunCli("batch " + ds + " --out " + dir + "/results.jsonl", "> /dev/null 2>&1", "POMONA_DEVICE=cpu-native").code, 0);
  const std::string site2 = dir + "/site2";
  const auto made2 = RunCli("report " + ds + " --results " + dir + "/results.jsonl --out " + site2, "2>&1",
                            "POMONA_DEVICE=cpu-native");
  ASSERT_EQ(made2.code, 0) << made2.out;
  const Browsed index2 = Browse(fs::path(site2) / "index.html", scratch);
  EXPECT_EQ(ConsoleLines(index2.log), std::vector<std::string>{});
  EXPECT_EQ(index2.page_requests, std::vector<std::string>{});
  for (const auto& c : clusters)
    EXPECT_NE(index2.dom.find("<tr class=\"cluster\" data-key=\"" + c.key + "\">"), std::string::npos) << c.key;

  // Bad input: one line naming the file, exit 1, and the report already there left whole.
  const std::string before = Slurp(site + "/index.html");
  WriteText(dir + "/garbage.db", "not a season store at all, just text\n");
  WriteText(dir + "/bad.jsonl", "{\"a\": 1}\n");
  for (const auto& [args, file] : std::vector<std::pair<std::string, std::string>>{
           {"report --store " + dir + "/garbage.db --out " + site, dir + "/garbage.db"},
           {"report --store " + dir + "/absent.db --out " + site, dir + "/absent.db"},
           {"report " + ds + " --results " + dir + "/bad.jsonl --out " + site, dir + "/bad.jsonl"}}) {
    const auto r = RunCli(args, "2>&1 >/dev/null", "POMONA_DEVICE=cpu-native");
    EXPECT_EQ(r.code, 1) << args << ": " << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
    EXPECT_NE(r.out.find(file), std::string::npos) << r.out;
  }
  EXPECT_EQ(Slurp(site + "/index.html"), before);

  // Screenshots: not blank (many pixels off the white page, and more than two colours' worth).
  for (const std::string& name : {std::string("index.html"), page_of[clusters.front().key]}) {
    const std::string png = (scratch / (name + ".png")).string();
    const Browsed shot = Browse(fs::path(site) / name, scratch, png);
    ASSERT_EQ(shot.code, 0) << shot.log;
    const cv::Mat img = cv::imread(png, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(img.empty()) << png;
    const double inked = double(cv::countNonZero(img < 200)) / img.total();
    cv::Scalar mean, sd;
    cv::meanStdDev(img, mean, sd);
    EXPECT_GT(inked, 0.01) << name;
    EXPECT_GT(sd[0], 10) << name;
  }
}

}  // namespace
}  // namespace pomona::test
