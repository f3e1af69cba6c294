// The voxel grid shader against pcl::VoxelGrid itself (leaf 0.5 mm), per fruitlet segment.
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>

#include "kernels/cloud/voxel_grid.h"
#include "tests/harness.h"
#include "tests/kernels/cloud_test_util.h"
#include "tests/kernels/voxel_match.h"

namespace pomona::test {
namespace {

std::vector<VoxelGrid::Voxel> PclVoxels(const float* pts4, size_t n, float leaf) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  for (size_t i = 0; i < n; ++i)
    if (pts4[4 * i + 3] != 0.f) cloud->push_back({pts4[4 * i], pts4[4 * i + 1], pts4[4 * i + 2]});
  pcl::VoxelGrid<pcl::PointXYZ> vg;
  vg.setInputCloud(cloud);
  vg.setLeafSize(leaf, leaf, leaf);
  pcl::PointCloud<pcl::PointXYZ> out;
  vg.filter(out);
  std::vector<VoxelGrid::Voxel> v;
  for (const auto& p : out) v.push_back({0, {p.x, p.y, p.z}});
  return v;
}

std::vector<float> RunGpu(const std::shared_ptr<Context>& ctx, const SegmentedPoints& data, CloudLayout& L,
                          std::vector<uint32_t>& counts) {
  L = CloudLayout::Build(data.segs_per_image, data.capacity, data.ids);
  auto LB = CloudLayoutBuffers::Upload(ctx, L).value();
  auto op = VoxelGrid::Create(ctx, 0.0005f).value();
  auto ws = op.MakeWorkspace(LB).value();
  auto in = Upload(ctx, data.pts4);
  auto out = PoisonedBuffer(ctx, L.slots * 4), dcounts = PoisonedBuffer(ctx, LB.nsegs);
  auto s = Stream::Create(ctx).value();
  EXPECT_TRUE(op.Record(*s, LB, ws, *in, *out, *dcounts).ok());
  EXPECT_TRUE(s->Run().ok());
  counts = ReadVec<uint32_t>(*dcounts, LB.nsegs);
  return Download(*out, L.slots * 4);
}

}  // namespace

TEST_F(DeviceTest, VoxelGridMatchesPclOnRandomFruitlets) {
  ForEachBackend([&] {
    const uint64_t seed = FreshSeed();
    auto data = RandomSegments(seed, {{2500, 30, 900}, {4000, 1}}, 0.05f);
    CloudLayout L;
    std::vector<uint32_t> counts;
    auto got = RunGpu(ctx, data, L, counts);
    for (size_t j = 0; j < counts.size(); ++j) {
      const auto& sg = L.segs[j];
      auto ref = PclVoxels(data.pts4.data() + 4 * sg.start, sg.capacity, 0.0005f);
      ASSERT_EQ(counts[j], ref.size()) << "segment " << j << " seed " << seed;
      ExpectSameVoxels(got.data() + 4 * sg.start, counts[j], ref, 1e-6f);
    }
  });
}

// Tie rule: points exactly on voxel boundaries (x = k * leaf in float and its neighbours one
// ulp away) land in the voxel PCL puts them in: floor(x * (1.0f / leaf)).
TEST_F(DeviceTest, VoxelGridBoundaryTiesMatchPcl) {
  ForEachBackend([&] {
    const float leaf = 0.0005f;
    SegmentedPoints data;
    data.segs_per_image = {1};
    std::mt19937_64 rng(FreshSeed());
    std::uniform_int_distribution<int> k(400, 900);
    for (int i = 0; i < 600; ++i) {
      float b[3];
      for (auto& c : b) c = float(k(rng)) * leaf;
      const int mode = i % 3;
      for (auto& c : b) c = mode == 0 ? c : (mode == 1 ? std::nextafter(c, 1.f) : std::nextafter(c, 0.f));
      data.pts4.insert(data.pts4.end(), {b[0], b[1] * 0.5f, b[2], 1.f});
    }
    data.capacity = {600};
    data.ids = {1};
    CloudLayout L;
    std::vector<uint32_t> counts;
    auto got = RunGpu(ctx, data, L, counts);
    auto ref = PclVoxels(data.pts4.data(), 600, leaf);
    ASSERT_EQ(counts[0], ref.size());
    // Centroids: a GPU may sum in another order or fused; 5e-7 m is ~16 ulp at these 0.45 m coordinates.
    ExpectSameVoxels(got.data(), counts[0], ref, 5e-7f);
  });
}

// PCL passes a cloud through unchanged when its index range overflows int32; so does the shader.
TEST_F(DeviceTest, VoxelGridOverflowPassesThroughLikePcl) {
  ForEachBackend([&] {
    SegmentedPoints data;
    data.segs_per_image = {1};
    std::mt19937_64 rng(FreshSeed());
    std::uniform_real_distribution<float> u(-2.f, 2.f);
    for (int i = 0; i < 300; ++i) data.pts4.insert(data.pts4.end(), {u(rng), u(rng), 2.f + u(rng), 1.f});
    data.capacity = {300};
    data.ids = {1};
    CloudLayout L;
    std::vector<uint32_t> counts;
    auto got = RunGpu(ctx, data, L, counts);
    auto ref = PclVoxels(data.pts4.data(), 300, 0.0005f);
    ASSERT_EQ(ref.size(), 300u);
    ASSERT_EQ(counts[0], 300u);
    ExpectSameVoxels(got.data(), counts[0], ref, 0.f);
  });
}

}  // namespace pomona::test
