// TrackPlant3D import on the real scans: every scan becomes a scan capture whose cloud keeps
// the organ labels; pairs are same-plant, earlier first, split by plant.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>

#include <filesystem>
#include <map>
#include <set>

#include "pipeline/capture/dataset.h"
#include "pipeline/capture/trackplant_import.h"
#include "tests/harness.h"

namespace fs = std::filesystem;
using namespace pomona;

TEST(TrackPlantImport, RealScansBecomeScanCapturesAndPairs) {
  POMONA_REQUIRE_DATA(src, "trackplant3d");
  const std::string out = (fs::temp_directory_path() / ("pomona_tp_" + std::to_string(::getpid()))).string();
  auto r = ImportTrackPlant(src, out);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->plants, 23);  // 3 maize + 20 tomato
  EXPECT_EQ(r->scans, 238);
  auto ds = Dataset::Load(out);
  ASSERT_TRUE(ds.ok()) << ds.error();
  EXPECT_EQ(ds->captures.size(), 238u);
  EXPECT_EQ(static_cast<int>(ds->pairs.size()), r->pairs);
  std::map<std::string, std::set<std::string>> plant_splits;
  for (const auto& p : ds->pairs) {
    EXPECT_GT(p.day_gap, 0);
    const std::string plant_a = p.a.substr(0, p.a.rfind("_D")), plant_b = p.b.substr(0, p.b.rfind("_D"));
    EXPECT_EQ(plant_a, plant_b);
    plant_splits[plant_a].insert(p.split);
  }
  for (const auto& [plant, splits] : plant_splits) EXPECT_EQ(splits.size(), 1u) << plant;
  // One scan in detail: the cloud matches the text file.
  auto c = ds->LoadCapture("maize_control_plant1_D00");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_TRUE(c->IsScan());
  EXPECT_EQ(c->source, CaptureSource::kReal);
  EXPECT_FALSE(c->tag_id.has_value());
  EXPECT_EQ(c->clouds->points.size(), 10000u);
  // First line of 1_maize_control_plant1_D00.txt (centimetres), stored in metres about the mean.
  double off[3] = {0, 0, 0}, sum[3] = {0, 0, 0};
  bool have_offset = false;
  for (const auto& cm : c->clouds->comments)
    if (std::sscanf(cm.c_str(), "offset_m %lf %lf %lf", &off[0], &off[1], &off[2]) == 3) have_offset = true;
  ASSERT_TRUE(have_offset);
  EXPECT_NEAR((c->clouds->points[0].x + off[0]) * 100, 6.528425, 1e-4);
  for (const auto& q : c->clouds->points) sum[0] += q.x, sum[1] += q.y, sum[2] += q.z;
  for (double v : sum) EXPECT_NEAR(v / c->clouds->points.size(), 0.0, 1e-6);
  EXPECT_EQ(c->clouds->instance[0], 1);
  EXPECT_EQ(c->labels->FruitletOf(0), 0);
  auto d = DaysBetween(ds->LoadCapture("maize_control_plant1_D00")->date, ds->LoadCapture("maize_control_plant1_D05")->date);
  EXPECT_EQ(*d, 5);
  fs::remove_all(out);
}

TEST(TrackPlantImport, MissingFolderIsAnError) {
  auto r = ImportTrackPlant("/nonexistent/trackplant", "/tmp/never");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("/nonexistent/trackplant: TrackPlant3D folder does not exist"), std::string::npos);
}
