// `pomona track` as a robot runs it: SIGKILLed at random points (at least 20 times) and run
// again, the season store ends identical in content to an uninterrupted run's; two processes
// on one store are serialised; --watch picks up capture folders as they appear; one JSON line
// per capture with persistent ids and latency; `growth --store` reads the tracks back.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <thread>

#include "pipeline/track/store.h"
#include "tests/harness.h"
#include "tests/store_dump.h"

namespace pomona::test {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string DumpOf(const std::string& path) {
  auto s = SeasonStore::Open(path);
  if (!s.ok()) return "cannot open: " + s.error();
  auto d = (*s)->Dump();
  return d.ok() ? *d : "cannot dump: " + d.error();
}

// `pomona track --store store ds` (native backend) in a child, output to out (or /dev/null).
pid_t StartTrack(const std::string& store, const std::vector<std::string>& args, const std::string& out = "/dev/null") {
  std::fflush(nullptr);  // or the child's freopen writes the parent's buffered output again
  pid_t pid = fork();
  if (pid == 0) {
    setenv("POMONA_DEVICE", "cpu-native", 1);
    if (FILE* f = std::freopen(out.c_str(), "w", stdout); !f) _exit(126);
    if (!std::freopen("/dev/null", "w", stderr)) _exit(126);
    std::vector<std::string> a = {POMONA_CLI, "track", "--store", store};
    a.insert(a.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& s : a) argv.push_back(s.data());
    argv.push_back(nullptr);
    execv(POMONA_CLI, argv.data());
    _exit(127);
  }
  return pid;
}

int Wait(pid_t pid) {
  int st = 0;
  waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

class TrackCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("pomona_track_cli_" + std::to_string(getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    ds_ = new std::string((*dir_ / "ds").string());
    seed_ = FreshSeed() % 100000;
    ASSERT_EQ(Sh("POMONA_DEVICE=cpu-native " POMONA_CLI " synth --out " + *ds_ + " --clusters 1 --seed " +
                 std::to_string(seed_) + " > /dev/null"),
              0);
    // The uninterrupted run, its JSON lines and its timing.
    whole_ = new std::string((*dir_ / "whole.db").string());
    const auto t0 = Clock::now();
    ASSERT_EQ(Wait(StartTrack(*whole_, {*ds_}, (*dir_ / "whole.jsonl").string())), 0);
    full_s_ = std::chrono::duration<double>(Clock::now() - t0).count();
    want_ = new std::string(DumpOf(*whole_));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_, delete ds_, delete whole_, delete want_;
  }
  static fs::path* dir_;
  static std::string *ds_, *whole_, *want_;
  static double full_s_;
  static uint64_t seed_;
};
fs::path* TrackCli::dir_ = nullptr;
std::string *TrackCli::ds_ = nullptr, *TrackCli::whole_ = nullptr, *TrackCli::want_ = nullptr;
double TrackCli::full_s_ = 0;
uint64_t TrackCli::seed_ = 0;

TEST_F(TrackCli, PrintsOneLinePerCaptureAndGrowthReadsTheStore) {
  std::ifstream in(*dir_ / "whole.jsonl");
  size_t lines = 0, with_id = 0, new_ids = 0;
  double worst = 0;
  for (std::string line; std::getline(in, line); ++lines) {
    const auto j = nlohmann::json::parse(line);
    EXPECT_TRUE(j.contains("capture") && j.contains("cluster") && j.contains("latency_ms")) << line;
    for (const char* stage : {"refine", "tag", "clouds", "associate", "store", "total"})
      EXPECT_TRUE(j["latency_ms"].contains(stage)) << stage << " in " << line;
    worst = std::max(worst, j["latency_ms"]["total"].get<double>());
    for (const auto& m : j["masks"])
      if (!m["fruitlet"].is_null()) {
        ++with_id;
        new_ids += m["new"].get<bool>();
        EXPECT_GE(m["score"].get<double>(), 0);
      }
  }
  EXPECT_GE(lines, 3u) << "seed " << seed_;
  // Most detections continue a track: a cluster of ~6 fruitlets over ~8 captures gives ~50
  // detections with an id of which ~8-12 new (measured on 2-cluster runs: 20 captures, ~20 new
  // of ~100); fewer than half new leaves room for several fruitlets more or less.
  EXPECT_GT(with_id, 12u);
  EXPECT_LT(new_ids * 2, with_id) << "seed " << seed_;
  std::printf("%zu captures in %.1f s, worst per-capture latency %.0f ms\n", lines, full_s_, worst);
  // Running it again over the same captures is a no-op.
  ASSERT_EQ(Wait(StartTrack(*whole_, {*ds_})), 0);
  EXPECT_TRUE(SameStore(DumpOf(*whole_), *want_));

  // `growth --store` reads the tracks back.
  const std::string csv = (*dir_ / "growth.csv").string();
  ASSERT_EQ(Sh("cd /tmp && " POMONA_CLI " growth --store " + *whole_ + " --csv " + csv + " > /dev/null"), 0);
  std::ifstream f(csv);
  std::string header, row;
  std::getline(f, header);
  EXPECT_NE(header.find("diameter_mm"), std::string::npos);
  size_t rows = 0;
  while (std::getline(f, row)) ++rows;
  EXPECT_GT(rows, 5u);
  // Bad input: one line naming the file.
  const std::string bogus = (*dir_ / "bogus.db").string();
  std::ofstream(bogus) << "not a database, just some text that is long enough to be a header of sorts\n";
  const std::string err = (*dir_ / "err.txt").string();
  EXPECT_NE(Sh("cd /tmp && " POMONA_CLI " growth --store " + bogus + " > /dev/null 2> " + err), 0);
  const std::string msg = Slurp(err);
  EXPECT_NE(msg.find(bogus), std::string::npos) << msg;
  EXPECT_EQ(std::count(msg.begin(), msg.end(), '\n'), 1) << msg;
  EXPECT_NE(Sh("cd /tmp && " POMONA_CLI " track --store " + bogus + " " + *ds_ + " > /dev/null 2> " + err), 0);
  EXPECT_NE(Slurp(err).find(bogus), std::string::npos) << Slurp(err);
  // A capture that is not there: one line naming it, and no new store left behind.
  const std::string fresh = (*dir_ / "fresh.db").string(), missing = (*dir_ / "no_such_capture").string();
  EXPECT_EQ(Sh("cd /tmp && " POMONA_CLI " track --store " + fresh + " " + missing + " > /dev/null 2> " + err), 1);
  EXPECT_NE(Slurp(err).find(missing), std::string::npos) << Slurp(err);
  EXPECT_FALSE(fs::exists(fresh));
}

TEST_F(TrackCli, KilledAtRandomPointsThenRerunEqualsUninterrupted) {
  const std::string store = (*dir_ / "killed.db").string();
  std::mt19937 rng(static_cast<unsigned>(FreshSeed()));
  // Kill within a run's first part (startup, schema, the first captures), so that each run gets
  // a little further and most kills land inside a capture's work or its transaction.
  std::uniform_real_distribution<double> delay(0.0, std::max(0.5, full_s_ / 4));
  int kills = 0, restarts = 0;
  while (kills < 20) {
    const pid_t pid = StartTrack(store, {*ds_});
    std::this_thread::sleep_for(std::chrono::duration<double>(delay(rng)));
    if (waitpid(pid, nullptr, WNOHANG) == pid) {  // it finished first: start the season over
      for (const char* ext : {"", "-wal", "-shm"}) fs::remove(store + ext);
      ++restarts;
      ASSERT_LT(restarts, 40) << "runs keep finishing before the kill";
      continue;
    }
    kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
    ++kills;
  }
  ASSERT_EQ(Wait(StartTrack(store, {*ds_})), 0);
  EXPECT_TRUE(SameStore(DumpOf(store), *want_)) << kills << " kills, " << restarts << " restarts";
}

TEST_F(TrackCli, TwoProcessesOnOneStoreAreSerialised) {
  const std::string store = (*dir_ / "two.db").string();
  const pid_t a = StartTrack(store, {*ds_}), b = StartTrack(store, {*ds_});
  EXPECT_EQ(Wait(a), 0);
  EXPECT_EQ(Wait(b), 0);
  // Both go through the captures in one order, each capture added once by whichever is first,
  // with the other's captures in its track: the store of one run.
  EXPECT_TRUE(SameStore(DumpOf(store), *want_));
}

TEST_F(TrackCli, WatchPicksUpCapturesAsTheyAppear) {
  const fs::path in = *dir_ / "incoming";
  fs::create_directories(in);
  const std::string store = (*dir_ / "watch.db").string(), out = (*dir_ / "watch.jsonl").string();
  const pid_t pid = StartTrack(store, {"--watch", in.string(), "--poll-ms", "50", "--idle-exit", "6"}, out);
  std::vector<fs::path> caps;
  for (const auto& e : fs::directory_iterator(*ds_))
    if (fs::exists(e.path() / "capture.json")) caps.push_back(e.path());
  std::sort(caps.begin(), caps.end());
  for (const auto& c : caps) {
    // As a writer does: fill a temp folder, then rename it into place.
    const fs::path tmp = in / (c.filename().string() + ".tmp-1");
    fs::copy(c, tmp, fs::copy_options::recursive);
    fs::rename(tmp, in / c.filename());
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(Wait(pid), 0);
  EXPECT_TRUE(SameStore(DumpOf(store), *want_));
  std::ifstream lines(out);
  size_t n = 0;
  for (std::string l; std::getline(lines, l);) ++n;
  EXPECT_EQ(n, caps.size());
}

}  // namespace
}  // namespace pomona::test
