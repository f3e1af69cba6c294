// The radius outlier shader against pcl::RadiusOutlierRemoval itself (2 mm, 20 neighbours).
#include <pcl/filters/radius_outlier_removal.h>
#include <pcl/point_types.h>

#include "kernels/cloud/radius_outlier.h"
#include "tests/harness.h"
#include "tests/kernels/cloud_test_util.h"

namespace pomona::test {
namespace {

std::vector<uint8_t> PclKeep(const float* pts4, size_t n, double radius, int min_n) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  for (size_t i = 0; i < n; ++i) cloud->push_back({pts4[4 * i], pts4[4 * i + 1], pts4[4 * i + 2]});
  pcl::RadiusOutlierRemoval<pcl::PointXYZ> ror;
  ror.setInputCloud(cloud);
  ror.setRadiusSearch(radius);
  ror.setMinNeighborsInRadius(min_n);
  pcl::Indices idx;
  ror.filter(idx);
  std::vector<uint8_t> keep(n, 0);
  for (auto i : idx) keep[i] = 1;
  return keep;
}

std::vector<uint32_t> RunGpu(const std::shared_ptr<Context>& ctx, const SegmentedPoints& data, double radius,
                             int min_n, CloudLayout& L) {
  L = CloudLayout::Build(data.segs_per_image, data.capacity, data.ids);
  auto LB = CloudLayoutBuffers::Upload(ctx, L).value();
  auto op = RadiusOutlier::Create(ctx, radius, min_n).value();
  auto pts = Upload(ctx, data.pts4);
  auto counts = UploadVec(ctx, data.capacity);
  auto keep = PoisonedBuffer(ctx, L.slots);
  auto s = Stream::Create(ctx).value();
  auto ws = op.MakeWorkspace(LB).value();
  EXPECT_TRUE(op.Record(*s, LB, ws, *pts, *counts, *keep).ok());
  EXPECT_TRUE(s->Run().ok());
  return ReadVec<uint32_t>(*keep, L.slots);
}

}  // namespace

TEST_F(DeviceTest, RadiusOutlierMatchesPclOnRandomFruitlets) {
  ForEachBackend([&] {
    const uint64_t seed = FreshSeed();
    auto data = RandomSegments(seed, {{1200, 21, 20}, {2500, 600}});
    CloudLayout L;
    auto got = RunGpu(ctx, data, 0.002, 20, L);
    size_t kept = 0, total = 0;
    for (size_t j = 0; j < L.segs.size(); ++j) {
      const auto& sg = L.segs[j];
      auto ref = PclKeep(data.pts4.data() + 4 * sg.start, sg.capacity, 0.002, 20);
      for (uint32_t e = 0; e < sg.capacity; ++e) {
        ASSERT_EQ(got[sg.start + e], ref[e]) << "segment " << j << " point " << e << " seed " << seed;
        kept += ref[e];
        ++total;
      }
    }
    EXPECT_GT(kept, total / 10);
    EXPECT_LT(kept, total);
  });
}

// Neighbour count and boundary: with radius 2^-9 (exact square) a centre with exactly N others
// at distance exactly r is kept for N >= min and removed for N = min - 1; the same others one
// ulp beyond r do not count. PCL agrees on every case.
TEST_F(DeviceTest, RadiusOutlierCountsAndTiesMatchPcl) {
  ForEachBackend([&] {
    const double r = 1.0 / 512;
    SegmentedPoints data;
    const int cases[4][2] = {{20, 0}, {19, 0}, {20, 1}, {25, 1}};  // others, beyond-by-one-ulp
    for (const auto& c : cases) {
      const float cx = 0.25f, cy = -0.125f, cz = 0.5f;
      std::vector<float> p = {cx, cy, cz, 1.f};
      for (int k = 0; k < c[0]; ++k) {
        const float sgn = (k & 1) ? 1.f : -1.f;
        const int axis = (k / 2) % 3;
        float q[3] = {cx, cy, cz};
        q[axis] += sgn * float(r);
        if (c[1] && k < 3) q[axis] = std::nextafter(q[axis], sgn > 0 ? 1.f : -1.f);
        // stack duplicates so the counts are exact (duplicates are neighbours of each other)
        p.insert(p.end(), {q[0], q[1], q[2], 1.f});
      }
      data.segs_per_image.push_back(1);
      data.capacity.push_back(uint32_t(p.size() / 4));
      data.ids.push_back(uint32_t(data.ids.size() + 1));
      data.pts4.insert(data.pts4.end(), p.begin(), p.end());
    }
    CloudLayout L;
    auto got = RunGpu(ctx, data, r, 20, L);
    const uint32_t want_centre[4] = {1, 0, 0, 1};
    for (size_t j = 0; j < L.segs.size(); ++j) {
      const auto& sg = L.segs[j];
      auto ref = PclKeep(data.pts4.data() + 4 * sg.start, sg.capacity, r, 20);
      for (uint32_t e = 0; e < sg.capacity; ++e) ASSERT_EQ(got[sg.start + e], ref[e]) << "case " << j << " point " << e;
      EXPECT_EQ(got[sg.start], want_centre[j]) << "case " << j;
    }
  });
}

}  // namespace pomona::test
