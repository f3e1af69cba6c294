// Live tracking (pipeline/track): the season store (schema, one transaction per capture,
// re-adding a no-op, refusing foreign files), the track-level id assignment and the tracking
// measures on hand-made cases, and the Tracker on a fresh synthetic orchard against its truth,
// continuing from the store alone.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include "pipeline/capture/dataset.h"
#include "pipeline/assoc/dataset_clouds.h"
#include "pipeline/track/mot_metrics.h"
#include "pipeline/track/store.h"
#include "pipeline/track/store_tracks.h"
#include "pipeline/track/track_association.h"
#include "pomona/tracker.h"
#include "tests/harness.h"
#include "tests/store_dump.h"

namespace pomona::test {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& what) {
  static int counter = 0;
  const fs::path d = fs::temp_directory_path() /
                     ("pomona_track_" + what + "_" + std::to_string(getpid()) + "_" + std::to_string(++counter));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::vector<Eigen::Vector3f> Blob(std::mt19937& rng, Eigen::Vector3f c, int n) {
  std::normal_distribution<float> g(0, 1);
  std::vector<Eigen::Vector3f> p;
  for (int i = 0; i < n; ++i) p.push_back(c + 0.004f * Eigen::Vector3f(g(rng), g(rng), g(rng)).normalized());
  return p;
}

TEST(SeasonStore, AddsCapturesInOneTransactionAndReadsThemBack) {
  const fs::path dir = TempDir("store");
  const std::string path = (dir / "season.db").string();
  std::mt19937 rng(static_cast<unsigned>(FreshSeed()));
  const auto pts = Blob(rng, {0.01f, 0.f, 0.f}, 60);
  {
    auto s = SeasonStore::Open(path);
    ASSERT_TRUE(s.ok()) << s.error();
    auto tx = (*s)->Begin();
    ASSERT_TRUE(tx.ok()) << tx.error();
    NewCapture c;
    c.name = "c0_d0";
    c.date = "2024-05-10";
    c.cluster_id = "c0";
    c.tag_source = "detected";
    c.tag_id = c.cluster_tag = 7;
    c.offset = {0.1f, 0.2f, 0.3f};
    c.method = "transformer";
    c.model = "m";
    c.observations.push_back({1, 0, true, {1, 2, 3}, 8.5, 0, &pts});
    c.observations.push_back({2, 0, false, {}, std::nullopt, 0, nullptr});  // no cloud
    c.observations.push_back({3, 0, true, {4, 5, 6}, std::nullopt, 0, &pts});
    auto id = (*s)->Add(c);
    ASSERT_TRUE(id.ok()) << id.error();
    ASSERT_TRUE(tx->Commit().ok());
    EXPECT_GT(c.observations[0].fruitlet, 0);
    EXPECT_NE(c.observations[0].fruitlet, c.observations[2].fruitlet);
    // A transaction dropped uncommitted leaves nothing.
    {
      auto t2 = (*s)->Begin();
      ASSERT_TRUE(t2.ok());
      NewCapture d = c;
      d.name = "c0_d1";
      ASSERT_TRUE((*s)->Add(d).ok());
    }
    auto gone = (*s)->FindCapture("c0_d1");
    ASSERT_TRUE(gone.ok());
    EXPECT_FALSE(gone->has_value());
    // The same name again violates UNIQUE: the store refuses it (the tracker checks first).
    auto t3 = (*s)->Begin();
    ASSERT_TRUE(t3.ok());
    EXPECT_FALSE((*s)->Add(c).ok());
  }
  auto s = SeasonStore::Open(path);  // reopened: the content is on disk
  ASSERT_TRUE(s.ok()) << s.error();
  auto cap = (*s)->FindCapture("c0_d0");
  ASSERT_TRUE(cap.ok() && cap->has_value());
  EXPECT_EQ((*cap)->tag_id, 7);
  EXPECT_EQ((*cap)->offset, Eigen::Vector3f(0.1f, 0.2f, 0.3f));
  auto obs = (*s)->Observations((*cap)->id, true);
  ASSERT_TRUE(obs.ok()) << obs.error();
  ASSERT_EQ(obs->size(), 3u);
  EXPECT_EQ((*obs)[0].number, 1);
  EXPECT_EQ((*obs)[1].fruitlet, 0);
  EXPECT_EQ((*obs)[2].number, 2);
  EXPECT_EQ((*obs)[0].points, pts);  // float32 clouds round-trip exactly
  EXPECT_TRUE((*obs)[1].points.empty());
  ASSERT_TRUE((*obs)[0].diameter_mm.has_value());
  EXPECT_EQ(*(*obs)[0].diameter_mm, 8.5);
  auto clusters = (*s)->Clusters();
  ASSERT_TRUE(clusters.ok());
  ASSERT_EQ(clusters->size(), 1u);
  EXPECT_EQ((*clusters)[0].key, "tag 7");
  auto dump = (*s)->Dump();
  ASSERT_TRUE(dump.ok());
  EXPECT_NE(dump->find("'c0_d0'"), std::string::npos);
  fs::remove_all(dir);
}

TEST(SeasonStore, RefusesFilesThatAreNotStores) {
  const fs::path dir = TempDir("foreign");
  const std::string text = (dir / "notes.txt").string();
  std::ofstream(text) << "these are not the droids you are looking for, not an SQLite file at all\n";
  auto a = SeasonStore::Open(text);
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.error().find(text), std::string::npos) << a.error();
  EXPECT_EQ(a.error().find('\n'), std::string::npos) << a.error();
  // An SQLite file of another schema version.
  const std::string other = (dir / "other.db").string();
  ASSERT_TRUE(SeasonStore::Open(other).ok());
  ASSERT_EQ(Sh("/usr/bin/python3 -c \"import sqlite3; c = sqlite3.connect('" + other +
               "'); c.execute('PRAGMA user_version=99'); c.commit()\""),
            0);
  auto b = SeasonStore::Open(other);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().find("schema version 99"), std::string::npos) << b.error();
  fs::remove_all(dir);
}

ClusterCloud Cloud(std::mt19937& rng, const std::vector<int>& masks) {
  ClusterCloud c;
  for (int m : masks) c.fruitlets.push_back({m, Blob(rng, Eigen::Vector3f(0.01f * m, 0, 0), 60)});
  return c;
}

TEST(TrackAssociation, RecognisesAFruitletMissedInTheLatestCapture) {
  std::mt19937 rng(static_cast<unsigned>(FreshSeed()));
  // History newest first: h0 (latest) lacks fruitlet 30; h1 has it as mask 3.
  ClusterCloud h0 = Cloud(rng, {1, 2}), h1 = Cloud(rng, {1, 2, 3}), b = Cloud(rng, {5, 6, 7, 8});
  std::vector<HistoryCapture> hist = {{&h0, {{1, 10}, {2, 20}}}, {&h1, {{1, 10}, {2, 20}, {3, 30}}}};
  Association a0, a1;
  a0.matches = {{1, 5, 0.9f}, {2, 6, 0.4f}};
  // h1 disagrees about 6 (says 20 is 7) but agrees on 5; it also finds 30 as 8.
  a1.matches = {{1, 5, 0.8f}, {2, 7, 0.3f}, {3, 8, 0.7f}};
  const auto m = AssignTrackIds(b, hist, {a0, a1});
  ASSERT_EQ(m.size(), 4u);
  EXPECT_EQ(m[0].mask, 5);
  EXPECT_EQ(m[0].fruitlet, 10);
  EXPECT_EQ(m[0].votes, 2);
  EXPECT_NEAR(m[0].score, 1.7f, 1e-6);
  EXPECT_EQ(m[1].fruitlet, 20);  // 0.4 beats 0.3
  EXPECT_EQ(m[2].fruitlet, 0);   // one id per fruitlet: 7 is new
  EXPECT_EQ(m[3].fruitlet, 30);  // recognised through the earlier capture
  // Votes below min_score give no id: 6 (0.4) and 8 (0.7) become new at 1.0; 5 (1.7) stays.
  const auto strict = AssignTrackIds(b, hist, {a0, a1}, 1.0);
  EXPECT_EQ(strict[0].fruitlet, 10);
  EXPECT_EQ(strict[1].fruitlet, 0);
  EXPECT_EQ(strict[3].fruitlet, 0);
  // Chained (latest only): 8 would be new.
  const auto chain = AssignTrackIds(b, {hist[0]}, {a0});
  EXPECT_EQ(chain[3].fruitlet, 0);
}

TEST(MotMetrics, CountsSwitchesFragmentsAndIdf1) {
  // One true fruitlet over 4 frames given ids A A B A, another always C; a false detection gets D.
  std::vector<MotFrame> f(4);
  const int64_t A = 1, B = 2, C = 3, D = 4;
  for (auto& x : f) x.cluster = "tag 1";
  f[0].detections = {{0, A}, {1, C}};
  f[1].detections = {{0, A}, {1, C}, {-1, D}};
  f[2].detections = {{0, B}, {1, C}};
  f[3].detections = {{0, A}, {1, 0}};  // 1 missed (no id)
  const MotSummary s = ScoreTracks(f);
  EXPECT_EQ(s.truth, 8);
  EXPECT_EQ(s.predicted, 8);
  EXPECT_EQ(s.id_switches, 2);  // A->B, B->A
  EXPECT_EQ(s.fragments, 1);    // fruitlet 0 over {A, B}
  EXPECT_EQ(s.misses, 1);
  EXPECT_EQ(s.false_ids, 1);
  EXPECT_EQ(s.idtp, 6);         // 0<->A: 3, 1<->C: 3
  EXPECT_NEAR(s.idf1, 12.0 / 16.0, 1e-12);
  EXPECT_NEAR(s.mota, 1 - 4.0 / 8.0, 1e-12);
  EXPECT_EQ(s.true_fruitlets, 2);
  EXPECT_EQ(s.ids, 4);
}

// A fresh synthetic orchard: the tracker's ids against the truth, and a season continued from
// the store alone (a second Tracker on the same file) equal to one tracker's whole run.
TEST(Tracker, FollowsSyntheticFruitletsAndContinuesFromTheStore) {
  const fs::path dir = TempDir("orchard");
  const std::string ds = (dir / "ds").string();
  const uint64_t seed = FreshSeed() % 100000;
  ASSERT_EQ(Sh("POMONA_DEVICE=cpu-native " POMONA_CLI " synth --out " + ds + " --clusters 2 --seed " +
               std::to_string(seed) + " > /dev/null && POMONA_DEVICE=cpu-native " POMONA_CLI " extract-dataset " + ds +
               " > /dev/null 2>&1"),
            0)
      << "seed " << seed;
  auto d = Dataset::Load(ds);
  ASSERT_TRUE(d.ok()) << d.error();
  struct Cap {
    CaptureInfo info;
    ClusterCloud cloud;
    std::map<int, int> labels;
  };
  std::vector<Cap> caps;
  for (const auto& name : d->captures) {
    auto meta = d->LoadCapture(name, false);
    ASSERT_TRUE(meta.ok()) << meta.error();
    auto cloud = LoadCaptureClouds(*d, name);
    ASSERT_TRUE(cloud.ok()) << cloud.error();
    Cap c{{name, meta->cluster_id, meta->date, meta->tag_id}, *cloud, {}};
    for (const auto& f : c.cloud.fruitlets)
      if (!f.points.empty()) c.labels[f.id] = meta->labels->FruitletOf(f.id);
    caps.push_back(std::move(c));
  }
  std::stable_sort(caps.begin(), caps.end(), [](const Cap& a, const Cap& b) { return a.info.date < b.info.date; });

  auto ctx = Context::Create({.device = "cpu-native"}).value();
  const std::string whole = (dir / "whole.db").string(), halves = (dir / "halves.db").string();
  std::vector<MotFrame> frames;
  {
    auto t = Tracker::Open(whole, {}, ctx);
    ASSERT_TRUE(t.ok()) << t.error();
    for (const auto& c : caps) {
      auto r = (*t)->AddClouds(c.info, c.cloud);
      ASSERT_TRUE(r.ok()) << r.error();
      MotFrame f{r->cluster.key, {}};
      for (const auto& tf : r->fruitlets)
        if (c.labels.count(tf.mask)) f.detections.push_back({c.labels.at(tf.mask), tf.fruitlet});
      frames.push_back(f);
      // Adding it again changes nothing and gives the same ids.
      auto again = (*t)->AddClouds(c.info, c.cloud);
      ASSERT_TRUE(again.ok());
      EXPECT_TRUE(again->already);
      ASSERT_EQ(again->fruitlets.size(), r->fruitlets.size());
      for (size_t i = 0; i < r->fruitlets.size(); ++i) EXPECT_EQ(again->fruitlets[i].fruitlet, r->fruitlets[i].fruitlet);
    }
  }
  const MotSummary m = ScoreTracks(frames);
  std::printf("seed %llu: %zu captures, IDF1 %.3f, %ld switches\n", static_cast<unsigned long long>(seed), caps.size(),
              m.idf1, m.id_switches);
  // Measured IDF1 0.92-1.00 over ten seeds, and 0.750 (3 switches) on seed 21332, whose 11
  // captures hold ~40 true detections: 0.7 leaves room for a fruitlet or two mis-tracked over
  // the season.
  EXPECT_GT(m.idf1, 0.7) << "seed " << seed << " switches " << m.id_switches;
  EXPECT_GT(m.truth, 20);  // two clusters of >= 3 fruitlets on >= 2 captures each
  {
    const size_t half = caps.size() / 2;
    for (int part = 0; part < 2; ++part) {
      auto t = Tracker::Open(halves, {}, ctx);  // a new process's tracker: only the store carries over
      ASSERT_TRUE(t.ok()) << t.error();
      for (size_t i = part ? half : 0; i < (part ? caps.size() : half); ++i) ASSERT_TRUE((*t)->AddClouds(caps[i].info, caps[i].cloud).ok());
    }
  }
  auto a = SeasonStore::Open(whole), b = SeasonStore::Open(halves);
  ASSERT_TRUE(a.ok() && b.ok());
  const std::string da = (*a)->Dump().value(), db = (*b)->Dump().value();
  EXPECT_TRUE(SameStore(db, da));
  // The store read back as growth tracks: one track per persistent fruitlet.
  auto season = ReadSeason(**a);
  ASSERT_TRUE(season.ok()) << season.error();
  EXPECT_EQ(season->captures.size(), caps.size());
  size_t tracks = 0;
  for (const auto& ts : season->tracks) tracks += ts.size();
  EXPECT_EQ(static_cast<long>(tracks), m.ids);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pomona::test
