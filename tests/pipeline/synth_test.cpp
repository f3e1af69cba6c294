// The synthetic orchard: schedule and model statistics match the parameters, ground-truth
// disparity puts every visible fruitlet pixel on the fruitlet's true surface, the AprilTag
// library reads the cluster id off the left images, and output bytes don't depend on threads.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "pipeline/capture/dataset.h"
#include "pipeline/capture/dataset_stats.h"
#include "pipeline/capture/tag_detect.h"
#include "pipeline/synth/orchard.h"
#include "pipeline/synth/schedule.h"
#include "pipeline/synth/synth.h"
#include "tests/harness.h"

namespace fs = std::filesystem;
using namespace pomona;
using pomona::test::Slurp;

namespace {

std::string TempDir(const std::string& tag) {
  fs::path p = fs::temp_directory_path() / ("pomona_synth_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p.string();
}

// A quarter-resolution rig keeps whole-dataset tests fast; geometry is unchanged.
SynthParams SmallRig(SynthParams p = {}) {
  p.rig = "custom";
  p.width = 360, p.height = 270;
  p.f_px /= 4, p.cx_px /= 4, p.cy_px /= 4;
  p.min_mask_pixels = 10;
  return p;
}

}  // namespace

TEST(SynthPlan, DayGapsSplitsAndSizeMatchTheParameters) {
  SynthParams p;
  p.clusters = 3000;
  auto plan = synth::MakePlan(p);
  ASSERT_TRUE(plan.ok()) << plan.error();
  std::map<int, double> gaps;
  for (const auto& pr : plan->pairs) gaps[pr.day_gap] += 1.0 / plan->pairs.size();
  const std::map<int, double> want = {{1, .19}, {2, .38}, {3, .18}, {4, .11}, {5, .08}, {7, .06}};
  for (auto [g, s] : want) EXPECT_NEAR(gaps[g], s, 0.02) << "gap " << g;
  EXPECT_EQ(gaps.count(6), 0u);
  EXPECT_EQ(gaps.size(), 6u);
  std::map<std::string, int> split;
  for (const auto& s : plan->cluster_split) ++split[s];
  EXPECT_EQ(split["train"], 1800);
  EXPECT_EQ(split["val"], 600);
  EXPECT_EQ(split["test"], 600);
  // Default size: about the paper's 1350 captures and 4000+ cross-day pairs.
  SynthParams d;
  auto def = synth::MakePlan(d);
  ASSERT_TRUE(def.ok());
  EXPECT_NEAR(static_cast<double>(def->captures.size()), 1350, 120);
  EXPECT_GT(def->pairs.size(), 3800u);
  for (const auto& pr : def->pairs) EXPECT_LT(pr.a, pr.b);  // same cluster, a earlier by name/date
}

TEST(SynthModel, FruitletsPerClusterGrowthAndDropMatchTheParameters) {
  SynthParams p;
  double n_sum = 0, drops = 0, total = 0;
  std::map<int, double> d_sum, d_n;
  const int clusters = 600;
  for (int c = 0; c < clusters; ++c) {
    auto m = synth::MakeCluster(p, c);
    n_sum += m.fruitlets.size();
    EXPECT_GE(m.fruitlets.size(), 3u);
    EXPECT_LE(m.fruitlets.size(), 8u);
    for (int day : {0, 2, 4}) {
      auto w = synth::BuildWorld(m, p, day, day);
      for (size_t k = 0; k < m.fruitlets.size(); ++k)
        if (!m.fruitlets[k].drops) d_sum[day] += w.fruitlets[k].diameter_mm, d_n[day] += 1;
    }
    for (const auto& f : m.fruitlets) drops += f.drops, total += 1;
  }
  EXPECT_NEAR(n_sum / clusters, 5.56, 0.15);
  // A typical fruitlet: about 5.5 -> 7.9 -> 9.7 mm on days 1, 3, 5 (our days 0, 2, 4).
  EXPECT_NEAR(d_sum[0] / d_n[0], 5.6, 0.3);
  EXPECT_NEAR(d_sum[2] / d_n[2], 7.95, 0.3);
  EXPECT_NEAR(d_sum[4] / d_n[4], 9.75, 0.35);
  // The king never drops, so the share is drop_fraction over the laterals.
  EXPECT_NEAR(drops / total, p.drop_fraction * (1 - 1 / 5.56), 0.03);
}

TEST(SynthRender, GroundTruthDisparityPutsVisiblePixelsOnTheTrueSurface) {
  SynthParams p;
  p.mask_dilate_max_px = p.mask_erode_max_px = 0;  // masks = exact visible pixels
  p.miss_prob = 0, p.false_detection_prob = 0, p.miss_visible_fraction = 0;
  p.write_disparity = false;
  auto rigs = LoadRigs(p);
  ASSERT_TRUE(rigs.ok());
  int checked = 0, on_lobes = 0;
  for (int cluster : {0, 1, 2}) {
    auto c = SynthesizeCapture(p, *rigs, cluster, 1, 2, 0, "2022-05-23");
    ASSERT_TRUE(c.ok()) << c.error();
    const double f = c->camera->f(), cx = c->camera->cx(), cy = c->camera->cy(), B = c->camera->baseline();
    for (const auto& m : c->masks) {
      const int fid = c->labels->FruitletOf(m.id);
      ASSERT_GE(fid, 0);
      const FruitletTruth* t = c->labels->Truth(fid);
      ASSERT_NE(t, nullptr);
      EXPECT_EQ(m.Area(), t->visible_pixels);
      double worst = 0;
      for (const cv::Point& px : m.Pixels()) {
        const double d = c->gt_disparity(px.y, px.x);
        ASSERT_GT(d, 0);
        const double z = f * B / d;
        const cv::Vec3d X((px.x - cx) * z / f, (px.y - cy) * z / f, z);
        // On the union of body and lobes: on one part's surface, outside (or on) every other.
        auto radius = [&](const cv::Point3d& centre, const cv::Vec3d& semi) {
          const cv::Vec3d q = t->rotation.t() * (X - cv::Vec3d(centre.x, centre.y, centre.z));
          return std::sqrt(std::pow(q[0] / semi[0], 2) + std::pow(q[1] / semi[1], 2) + std::pow(q[2] / semi[2], 2));
        };
        double r = radius(t->centre_m, t->semi_axes_m);
        const double body = r;
        for (const LobeTruth& lb : t->lobes) r = std::min(r, radius(lb.centre_m, lb.semi_axes_m));
        on_lobes += r < body - 1e-6;
        worst = std::max(worst, std::fabs(r - 1));
        ++checked;
      }
      EXPECT_LT(worst, 1e-4) << "cluster " << cluster << " fruitlet " << fid;
    }
    // Exact rectified stereo: a fruitlet pixel's disparity lands on the same surface point
    // in the right image, so the colours agree up to sensor noise on average.
  }
  EXPECT_GT(checked, 5000);
  EXPECT_GT(on_lobes, 100);  // the lobes are rendered and seen
}

TEST(SynthRender, AprilTagLibraryReadsTheClusterId) {
  SynthParams p;
  p.write_disparity = false;
  auto rigs = LoadRigs(p);
  ASSERT_TRUE(rigs.ok());
  int right = 0, total = 0;
  for (int cluster = 0; cluster < 20; ++cluster) {
    const int session = cluster % 3;
    auto c = SynthesizeCapture(p, *rigs, cluster + 10, session, session * 2, cluster % 2, "2021-05-20");
    ASSERT_TRUE(c.ok()) << c.error();
    cv::Mat1b gray;
    cv::cvtColor(c->left, gray, cv::COLOR_BGR2GRAY);
    bool found = false;
    for (const auto& d : DetectTags36h11(gray))
      if (d.id == *c->tag_id) found = true;
    right += found;
    ++total;
    if (!found) std::printf("tag not found: cluster %d\n", cluster + 10);
  }
  EXPECT_GE(right, 19) << right << "/" << total;
}

TEST(SynthCli, SmallDatasetIsDeterministicAndItsStatsMatchItsLabels) {
  SynthParams p = SmallRig();
  p.clusters = 3;
  p.seed = 7;
  const std::string a = TempDir("a"), b = TempDir("b");
  auto ra = GenerateDataset(p, a, 1);
  ASSERT_TRUE(ra.ok()) << ra.error();
  auto rb = GenerateDataset(p, b, 2);
  ASSERT_TRUE(rb.ok()) << rb.error();
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), a);
    ASSERT_TRUE(fs::exists(fs::path(b) / rel)) << rel;
    EXPECT_EQ(Slurp(e.path().string()), Slurp((fs::path(b) / rel).string())) << rel << " differs between 1 and 2 threads";
    ++files;
  }
  EXPECT_GE(files, 8 * ra->captures);

  auto plan = synth::MakePlan(p);
  ASSERT_TRUE(plan.ok());
  auto ds = Dataset::Load(a);
  ASSERT_TRUE(ds.ok()) << ds.error();
  EXPECT_EQ(ds->captures.size(), plan->captures.size());
  EXPECT_EQ(ds->pairs.size(), plan->pairs.size());

  // The CLI prints the same statistics the library computes.
  const std::string cmd = std::string(POMONA_CLI) + " dataset-stats " + a + " --json > " + a + "_stats.json";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  auto j = nlohmann::json::parse(Slurp(a + "_stats.json"));
  EXPECT_EQ(j["captures"].get<int>(), static_cast<int>(plan->captures.size()));
  EXPECT_EQ(j["pairs"].get<int>(), static_cast<int>(plan->pairs.size()));
  EXPECT_EQ(j["clusters"].get<int>(), 3);
  double n = 0;
  for (int c = 0; c < 3; ++c) n += synth::MakeCluster(p, c).fruitlets.size();
  EXPECT_DOUBLE_EQ(j["fruitlets_per_cluster"].get<double>(), n / 3);
  EXPECT_DOUBLE_EQ(j["tag_ids_per_cluster"]["mean"].get<double>(), 1.0);
  const double vis = j["visible_fraction"].get<double>();
  EXPECT_GT(vis, 0.3);
  EXPECT_LE(vis, 1.0);
  EXPECT_GT(j["diameter_mm_by_day"]["0"]["mean"].get<double>(), 4.0);
  fs::remove_all(a), fs::remove_all(b), fs::remove(a + "_stats.json");
}

TEST(SynthCli, BadParamsAreOneLineErrors) {
  const std::string dir = TempDir("params");
  fs::create_directories(dir);
  std::ofstream(dir + "/p.json") << R"({"clusters": 2, "no_such_knob": 1})";
  const std::string cmd = std::string(POMONA_CLI) + " synth --out " + dir + "/out --params " + dir + "/p.json 2> " + dir + "/err.txt";
  EXPECT_NE(std::system(cmd.c_str()), 0);
  const std::string err = Slurp(dir + "/err.txt");
  EXPECT_NE(err.find("p.json: unknown parameter 'no_such_knob'"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1);
  auto p = ParamsFromJson(ParamsToJson(SynthParams{}), "round trip");
  ASSERT_TRUE(p.ok()) << p.error();
  EXPECT_EQ(ParamsToJson(*p), ParamsToJson(SynthParams{}));
  fs::remove_all(dir);
}
