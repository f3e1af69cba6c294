// `pomona batch`: a run killed part-way and resumed writes exactly the file an uninterrupted
// run writes; shards are disjoint and cover every pair.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "pipeline/capture/capture.h"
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
