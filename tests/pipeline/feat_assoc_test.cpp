// Feat-Assoc (pipeline/baselines/feat_assoc.h), the image-feature baseline: a capture against
// itself matches every fruitlet with a cloud to itself; on a fresh 2-cluster synthetic orchard
// `pomona eval --method feat` runs over every pair with an F1 well above chance (its val figure
// on the tuning orchard is ~90 %; the floor leaves room for a hard draw); a scan dataset, which
// has no images, is refused with one line.
#include <filesystem>
#include <nlohmann/json.hpp>

#include "pipeline/assoc/dataset_clouds.h"
#include "pipeline/baselines/baselines.h"
#include "pipeline/capture/dataset.h"
#include "tests/cli_run.h"
#include "tests/harness.h"

namespace pomona::test {
namespace {

namespace fs = std::filesystem;

class FeatAssocTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ds_ = new std::string(TempDir("pomona_feat_", "ds") + "/orchard");
    seed_ = FreshSeed() % 100000;
    ASSERT_EQ(RunCli("synth --out " + *ds_ + " --clusters 2 --seed " + std::to_string(seed_), "> /dev/null 2>&1",
                     "POMONA_DEVICE=cpu-native").code, 0);
    ASSERT_EQ(RunCli("extract-dataset " + *ds_, "> /dev/null 2>&1", "POMONA_DEVICE=cpu-native").code, 0);
  }
  static void TearDownTestSuite() { delete ds_; }
  static std::string* ds_;
  static uint64_t seed_;
};
std::string* FeatAssocTest::ds_ = nullptr;
uint64_t FeatAssocTest::seed_ = 0;

TEST_F(FeatAssocTest, ACaptureMatchesItself) {
  auto ds = Dataset::Load(*ds_);
  ASSERT_TRUE(ds.ok()) << ds.error();
  auto c = LoadCaptureClouds(*ds, ds->captures.front());
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_FALSE(CaptureFolderOf(*c).empty()) << c->source;
  auto method = MakeFeatAssociator(FeatAssocParams{}, 1);
  auto r = method->Run({{&*c, &*c}});
  ASSERT_TRUE(r.ok()) << r.error();
  size_t with_cloud = 0;
  for (const auto& f : c->fruitlets) with_cloud += !f.points.empty();
  ASSERT_GT(with_cloud, 0u);
  EXPECT_EQ((*r)[0].matches.size(), with_cloud) << "seed " << seed_;
  for (const Match& m : (*r)[0].matches) EXPECT_EQ(m.a, m.b);
}

TEST_F(FeatAssocTest, EvalRunsOverEveryPair) {
  const auto run = RunCli("eval " + *ds_ + " --method feat --split all --json", "2>/dev/null", "POMONA_DEVICE=cpu-native");
  ASSERT_EQ(run.code, 0) << run.out;
  const auto j = nlohmann::json::parse(run.out.substr(run.out.find('{')));
  auto ds = Dataset::Load(*ds_);
  ASSERT_TRUE(ds.ok());
  EXPECT_EQ(j["overall"]["pairs"].get<size_t>(), ds->pairs.size());
  EXPECT_GT(j["overall"]["f1"].get<double>(), 0.6) << "seed " << seed_;
  EXPECT_NE(j["method"].get<std::string>().find("feat"), std::string::npos);
}

TEST_F(FeatAssocTest, ScanDatasetsAreRefusedInOneLine) {
  // Scan captures: the same orchard's clouds as a scan dataset (clouds.ply in each capture).
  const std::string scans = TempDir("pomona_feat_", "scans");
  auto ds = Dataset::Load(*ds_);
  ASSERT_TRUE(ds.ok());
  for (const auto& name : ds->captures) {
    fs::create_directories(scans + "/" + name);
    fs::copy_file(*ds_ + "/clouds/" + name + ".ply", scans + "/" + name + "/clouds.ply");
    const std::string meta = Slurp(*ds_ + "/" + name + "/capture.json");
    WriteText(scans + "/" + name + "/capture.json", meta);
  }
  fs::copy_file(*ds_ + "/pairs.json", scans + "/pairs.json");
  const auto run = RunCli("eval " + scans + " --method feat --split all", "2>&1 >/dev/null", "POMONA_DEVICE=cpu-native");
  EXPECT_EQ(run.code, 1) << run.out;
  EXPECT_EQ(std::count(run.out.begin(), run.out.end(), '\n'), 1) << run.out;
  EXPECT_NE(run.out.find("no images"), std::string::npos) << run.out;
}

}  // namespace
}  // namespace pomona::test
