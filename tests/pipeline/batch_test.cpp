// `pomona batch`: a run killed part-way and resumed writes exactly the file an uninterrupted
// run writes; shards are disjoint and cover every pair.
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "pipeline/assoc/batch_plan.h"
#include "pipeline/assoc/results_file.h"
#include "pomona/capture.h"
#include "pipeline/capture/dataset.h"
#include <nlohmann/json.hpp>

#include "tests/harness.h"

namespace pomona::test {
namespace {

namespace fs = std::filesystem;

// A dataset of scan captures (clouds.ply) of 4 clusters on 4 days: 24 cross-day pairs.
std::string MakeScanDataset(uint64_t seed) {
  const fs::path dir = fs::temp_directory_path() / ("pomona_batch_" + std::to_string(getpid()) + "_" + std::to_string(seed % 100000));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::mt19937 rng(static_cast<unsigned>(seed));
  std::normal_distribution<float> g(0, 1);
  std::uniform_real_distribution<float> u(-0.03f, 0.03f);
  std::vector<Pair> pairs;
  for (int cluster = 0; cluster < 4; ++cluster) {
    std::vector<cv::Point3f> centres;
    for (int k = 0; k < 5; ++k) centres.emplace_back(u(rng), u(rng), u(rng));
    for (int day = 0; day < 4; ++day) {
      Capture c;
      c.name = "c" + std::to_string(cluster) + "_d" + std::to_string(day);
      c.cluster_id = std::to_string(cluster);
      c.date = "2024-05-1" + std::to_string(day);
      c.camera_info_file = "";
      Labels labels;
      PlyCloud cloud;
      for (int k = 0; k < 5; ++k) {
        labels.detection_fruitlet[k + 1] = k;
        for (int i = 0; i < 200; ++i) {
          cv::Point3f d(g(rng), g(rng), g(rng));
          d *= 0.004f / std::sqrt(d.dot(d));
          cloud.points.push_back(centres[k] + d + cv::Point3f(0.001f * day, 0, 0));
          cloud.instance.push_back(k + 1);
        }
      }
      c.labels = labels;
      c.clouds = cloud;
      EXPECT_TRUE(c.Save((dir / c.name).string()).ok());
      for (int earlier = 0; earlier < day; ++earlier)
        pairs.push_back({"c" + std::to_string(cluster) + "_d" + std::to_string(earlier), c.name, day - earlier,
                         cluster < 2 ? "train" : (cluster == 2 ? "val" : "test")});
    }
  }
  EXPECT_TRUE(WritePairs((dir / "pairs.json").string(), pairs).ok());
  return dir.string();
}

size_t Lines(const std::string& s) { return static_cast<size_t>(std::count(s.begin(), s.end(), '\n')); }

// The library half of `pomona batch` (pipeline/assoc/batch_plan.h, results_file.h).
TEST(BatchPlan, CoversEveryPairInOrderAndEndsBatchesAtClusters) {
  // Clusters of 6, 2 and 5 pairs (a capture pair joins its captures' cluster), batch size 4.
  std::vector<Pair> pairs;
  auto add = [&](const std::string& cluster, int n) {
    for (int i = 0; i < n; ++i) pairs.push_back({cluster + std::to_string(i), cluster + std::to_string(i + 1), 1, "test"});
  };
  add("a", 6), add("b", 2), add("c", 5);
  const auto jobs = Batches(pairs, 4);
  size_t next = 0;
  for (const auto& [b0, b1] : jobs) {
    EXPECT_EQ(b0, next);
    EXPECT_GT(b1, b0);
    EXPECT_LE(b1 - b0, 6u);  // at most 1.5 x the batch size
    next = b1;
  }
  EXPECT_EQ(next, pairs.size());
  // Cluster a's 6 pairs fit 1.5 x 4: one batch; b and c: the next ends where c's cluster would pass 6.
  ASSERT_GE(jobs.size(), 2u);
  EXPECT_EQ(jobs[0], std::make_pair(size_t{0}, size_t{6}));
}

TEST(ResultsFileTest, LocksAppendsWholeLinesAndResumesOverATornOne) {
  const fs::path dir = fs::temp_directory_path() / ("pomona_results_" + std::to_string(getpid()) + "_" +
                                                     std::to_string(FreshSeed() % 100000));
  fs::create_directories(dir);
  const std::string path = (dir / "r.jsonl").string();
  {
    ResultsFile f;
    ASSERT_TRUE(f.Open(path, true).ok());
    ResultsFile second;
    const auto st = second.Open(path, false);
    ASSERT_FALSE(st.ok());
    EXPECT_NE(st.error().find("another pomona batch"), std::string::npos) << st.error();
    ASSERT_TRUE(f.Append("{\"a\":\"x\",\"b\":\"y\"}\n{\"a\":\"x\",\"b\":\"z\"}\n").ok());
  }
  {  // a torn last line (a killed run) is dropped, the finished ones are read back
    std::ofstream(path, std::ios::app) << "{\"a\":\"y\",\"b";
    auto done = FinishedPairs(path);
    ASSERT_TRUE(done.ok()) << done.error();
    EXPECT_EQ(*done, (std::set<std::string>{PairKey("x", "y"), PairKey("x", "z")}));
    std::ifstream in(path);
    const std::string content((std::istreambuf_iterator<char>(in)), {});
    EXPECT_EQ(Lines(content), 2u);
    EXPECT_EQ(content.back(), '\n');
  }
  {  // a line that is not a result refuses, naming the file and the line
    std::ofstream(path, std::ios::app) << "not json\n";
    auto done = FinishedPairs(path);
    ASSERT_FALSE(done.ok());
    EXPECT_NE(done.error().find(path + ": line 3"), std::string::npos) << done.error();
  }
  {  // a file this run created and never wrote is removed when the run is abandoned
    const std::string fresh = (dir / "fresh.jsonl").string();
    ResultsFile f;
    ASSERT_TRUE(f.Open(fresh, true).ok());
    f.Abandon();
    EXPECT_FALSE(fs::exists(fresh));
  }
  fs::remove_all(dir);
}

TEST(Batch, KilledAndResumedEqualsUninterrupted) {
  const std::string ds = MakeScanDataset(FreshSeed());
  const std::string cli = POMONA_CLI, full = ds + "/full.jsonl", cut = ds + "/cut.jsonl";
  ASSERT_EQ(Sh(cli + " batch " + ds + " --method icp --batch-size 1 --out " + full), 0);
  const std::string want = Slurp(full);
  ASSERT_EQ(Lines(want), 24u);

  // A real SIGKILL once a few lines are out, then resume.
  pid_t pid = fork();
  if (pid == 0) {
    execl(POMONA_CLI, POMONA_CLI, "batch", ds.c_str(), "--method", "icp", "--batch-size", "1", "--threads", "1", "--out",
          cut.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  for (int i = 0; i < 2000 && Lines(Slurp(cut)) < 3; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  EXPECT_LT(Lines(Slurp(cut)), 24u) << "the run finished before it could be killed";
  ASSERT_EQ(Sh(cli + " batch " + ds + " --method icp --resume --out " + cut), 0);
  EXPECT_EQ(Slurp(cut), want);

  // A torn last line (a kill inside write) is dropped and redone.
  {
    std::ofstream f(cut, std::ios::binary | std::ios::trunc);
    f << want.substr(0, want.find('\n', want.size() / 2) + 1) << "{\"a\": \"c0_d";
  }
  ASSERT_EQ(Sh(cli + " batch " + ds + " --method icp --resume --out " + cut), 0);
  EXPECT_EQ(Slurp(cut), want);
  // Without --resume an existing output is refused, not overwritten.
  EXPECT_NE(Sh(cli + " batch " + ds + " --method icp --out " + cut + " 2>/dev/null"), 0);
  fs::remove_all(ds);
}

// Runs `pomona batch ... --batch-size 1 --threads 1 --out out` in a child; returns its pid.
pid_t StartBatch(const std::string& ds, const std::string& out, bool resume = false) {
  pid_t pid = fork();
  if (pid == 0) {
    const int devnull = ::open("/dev/null", O_WRONLY);
    dup2(devnull, 2);
    execl(POMONA_CLI, POMONA_CLI, "batch", ds.c_str(), "--method", "icp", "--batch-size", "1", "--threads", "1", "--out",
          out.c_str(), resume ? "--resume" : static_cast<char*>(nullptr), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

void WaitForLines(const std::string& path, size_t n) {
  for (int i = 0; i < 5000 && Lines(Slurp(path)) < n; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(2));
}

// Item 5 of the reliability issue: a full disk, a second run on the same file, SIGTERM.
TEST(Batch, FullDiskKeepsFinishedLinesAndResumeCompletes) {
  const std::string ds = MakeScanDataset(FreshSeed() + 2);
  const std::string cli = POMONA_CLI, full = ds + "/full.jsonl", cut = ds + "/cut.jsonl";
  ASSERT_EQ(Sh(cli + " batch " + ds + " --method icp --out " + full), 0);
  const std::string want = Slurp(full);
  ASSERT_EQ(Lines(want), 24u);
  ASSERT_GT(want.size(), 6000u);
  // A 4 KiB file-size limit stands in for a full disk: the write that crosses it fails.
  const int code = Sh("bash -c 'ulimit -f 8; exec " + cli + " batch " + ds + " --method icp --batch-size 1 --out " + cut +
                      "' 2> " + ds + "/err.txt");
  EXPECT_NE(code, 0);
  const std::string err = Slurp(ds + "/err.txt");
  EXPECT_NE(err.find(cut + ": write failed"), std::string::npos) << err;
  EXPECT_NE(err.find("--resume continues"), std::string::npos) << err;
  const std::string got = Slurp(cut);
  EXPECT_GT(Lines(got), 0u);
  EXPECT_LT(Lines(got), 24u);
  EXPECT_EQ(want.compare(0, got.size(), got), 0) << "what was written is not a prefix of the full run";
  ASSERT_EQ(Sh(cli + " batch " + ds + " --method icp --resume --out " + cut + " 2>/dev/null"), 0);
  EXPECT_EQ(Slurp(cut), want);
  fs::remove_all(ds);
}

TEST(Batch, SecondRunOnTheSameFileRefusesWhileTheFirstRuns) {
  const std::string ds = MakeScanDataset(FreshSeed() + 3);
  const std::string cli = POMONA_CLI, out = ds + "/out.jsonl";
  // A running batch holds an exclusive lock on its output for the whole run; hold one here
  // (deterministic, unlike racing a real run) and a second batch must refuse and leave it be.
  const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(flock(fd, LOCK_EX | LOCK_NB), 0);
  for (const char* flags : {" --resume", ""}) {
    const int code = Sh(cli + " batch " + ds + " --method icp" + flags + " --out " + out + " 2> " + ds + "/err.txt");
    EXPECT_NE(code, 0) << flags;
    const std::string err = Slurp(ds + "/err.txt");
    if (*flags) EXPECT_NE(err.find(out + ": another pomona batch is writing it"), std::string::npos) << err;
    EXPECT_EQ(Slurp(out), "");
  }
  ::close(fd);  // the first run ends: now --resume goes ahead
  ASSERT_EQ(Sh(cli + " batch " + ds + " --method icp --resume --out " + out + " 2>/dev/null"), 0);
  EXPECT_EQ(Lines(Slurp(out)), 24u);
  fs::remove_all(ds);
}

TEST(Batch, SigtermFinishesTheLineInFlightAndResumeCompletes) {
  const std::string ds = MakeScanDataset(FreshSeed() + 4);
  const std::string cli = POMONA_CLI, full = ds + "/full.jsonl", cut = ds + "/cut.jsonl";
  ASSERT_EQ(Sh(cli + " batch " + ds + " --method icp --out " + full), 0);
  const std::string want = Slurp(full);
  for (int sig : {SIGTERM, SIGINT}) {
    fs::remove(cut);
    const pid_t pid = StartBatch(ds, cut);
    WaitForLines(cut, 2);
    kill(pid, sig);
    int status = 0;
    waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFEXITED(status)) << "signal " << sig << " killed the run instead of stopping it";
    const std::string got = Slurp(cut);
    if (WEXITSTATUS(status) == 0) {
      EXPECT_EQ(got, want);  // finished before the signal landed
    } else {
      EXPECT_EQ(WEXITSTATUS(status), 128 + sig);
      EXPECT_EQ(want.compare(0, got.size(), got), 0) << "only whole lines";
      EXPECT_EQ(got.back(), '\n');
    }
    ASSERT_EQ(Sh(cli + " batch " + ds + " --method icp --resume --out " + cut + " 2>/dev/null"), 0);
    EXPECT_EQ(Slurp(cut), want);
  }
  fs::remove_all(ds);
}

// A run that fails before its first line leaves no results file, so a rerun is not refused.
TEST(Batch, FailureOnTheFirstPairLeavesNoFileBehind) {
  const std::string ds = MakeScanDataset(FreshSeed() + 5);
  const std::string cli = POMONA_CLI, out = ds + "/out.jsonl";
  const std::string ply = ds + "/c0_d0/clouds.ply";
  ASSERT_TRUE(fs::exists(ply));
  const std::string bytes = Slurp(ply);
  std::ofstream(ply, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() / 2);
  for (int run = 0; run < 2; ++run) {
    EXPECT_NE(Sh(cli + " batch " + ds + " --method icp --out " + out + " 2> " + ds + "/err.txt"), 0);
    const std::string err = Slurp(ds + "/err.txt");
    EXPECT_NE(err.find("clouds.ply"), std::string::npos) << err;
    EXPECT_EQ(err.find("exists"), std::string::npos) << "the rerun was refused: " << err;
    EXPECT_FALSE(fs::exists(out));
  }
  fs::remove_all(ds);
}

TEST(Batch, ShardsAreDisjointAndCoverAllPairs) {
  const std::string ds = MakeScanDataset(FreshSeed() + 1);
  const std::string cli = POMONA_CLI;
  std::string all;
  for (int i = 0; i < 3; ++i) {
    const std::string out = ds + "/s" + std::to_string(i) + ".jsonl";
    ASSERT_EQ(Sh(cli + " batch " + ds + " --method icp --shard " + std::to_string(i) + "/3 --out " + out), 0);
    all += Slurp(out);
  }
  ASSERT_EQ(Sh(cli + " batch " + ds + " --method icp --out " + ds + "/one.jsonl"), 0);
  EXPECT_EQ(all, Slurp(ds + "/one.jsonl"));
  EXPECT_NE(Sh(cli + " batch " + ds + " --method icp --shard 3/3 --out " + ds + "/bad.jsonl 2>/dev/null"), 0);
  // --out -: the same lines on stdout, nothing but progress on stderr; no --resume there.
  ASSERT_EQ(Sh(cli + " batch " + ds + " --method icp --out - > " + ds + "/stdout.jsonl 2>/dev/null"), 0);
  EXPECT_EQ(Slurp(ds + "/stdout.jsonl"), Slurp(ds + "/one.jsonl"));
  EXPECT_EQ(Sh(cli + " batch " + ds + " --method icp --out - --resume > /dev/null 2>&1"), 64);
  fs::remove_all(ds);
}

// Batches on several workers (each its own device context and model) are written in order:
// the file is the one a single worker writes, on whichever device the tests run.
TEST(Batch, WorkersWriteTheFileOneWorkerWrites) {
  const std::string ds = MakeScanDataset(FreshSeed() + 2);
  const std::string cli = POMONA_CLI;
  ASSERT_EQ(Sh(cli + " batch " + ds + " --batch-size 5 --workers 1 --out " + ds + "/one.jsonl 2>/dev/null"), 0);
  ASSERT_EQ(Sh(cli + " batch " + ds + " --batch-size 5 --workers 3 --out " + ds + "/three.jsonl 2>/dev/null"), 0);
  const std::string one = Slurp(ds + "/one.jsonl");
  EXPECT_EQ(Lines(one), 24u);
  EXPECT_EQ(Slurp(ds + "/three.jsonl"), one);
  EXPECT_NE(Sh(cli + " batch " + ds + " --workers 0 --out " + ds + "/bad.jsonl 2>/dev/null"), 0);
  fs::remove_all(ds);
}

// --stats: one JSON line on stderr with the transformer's device counters, consistent with
// the run on lavapipe (every pair counted, at least one submit and wait, per-pair figures
// their ratios).
TEST(Batch, StatsLineCountsTheDeviceWork) {
  const std::string ds = MakeScanDataset(FreshSeed() + 3);
  const std::string cli = POMONA_CLI;
  if (Sh(cli + " devices --device llvmpipe > /dev/null 2>&1") != 0) GTEST_SKIP() << "no lavapipe (mesa-vulkan-drivers) here";
  ASSERT_EQ(Sh(cli + " batch " + ds + " --device llvmpipe --batch-size 8 --workers 1 --stats --out " + ds + "/s.jsonl 2> " +
               ds + "/err.txt"),
            0);
  std::istringstream err(Slurp(ds + "/err.txt"));
  std::string line, stats;
  while (std::getline(err, line))
    if (line.rfind("{\"stats\"", 0) == 0) stats = line;
  ASSERT_FALSE(stats.empty()) << Slurp(ds + "/err.txt");
  const auto j = nlohmann::json::parse(stats)["stats"];
  EXPECT_EQ(j["method"], "transformer");
  EXPECT_EQ(j["pairs"].get<double>(), 24);
  EXPECT_EQ(j["pairs_written"], 24);
  for (const char* k : {"submits", "host_waits", "dispatches", "barriers", "streams"}) EXPECT_GE(j[k].get<double>(), 1) << k;
  EXPECT_NEAR(j["barriers_per_pair"].get<double>(), j["barriers"].get<double>() / 24, 1e-9);
  EXPECT_LE(j["barriers"].get<double>(), j["commands"].get<double>());
  fs::remove_all(ds);
}

TEST(Eval, ScoresIcpOnScanDataset) {
  const std::string ds = MakeScanDataset(FreshSeed() + 2);
  const std::string png = ds + "/pr.png";
  ASSERT_EQ(Sh(std::string(POMONA_CLI) + " eval " + ds + " --method icp --split all --json --plot " + png + " > " + ds +
               "/eval.json"),
            0);
  auto j = nlohmann::json::parse(Slurp(ds + "/eval.json"));
  EXPECT_EQ(j["overall"]["pairs"], 24);
  EXPECT_GT(j["overall"]["f1"].get<double>(), 0.9);  // 1 mm drift per day: easy
  EXPECT_TRUE(j["by_day_gap"].contains("3"));
  EXPECT_TRUE(fs::exists(png));
  fs::remove_all(ds);
}

}  // namespace
}  // namespace pomona::test
