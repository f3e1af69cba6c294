#include "kernels/cloud/voxel_grid.h"

#include <algorithm>
#include <cmath>

#include "tests/harness.h"
#include "tests/kernels/cloud_test_util.h"
#include "tests/kernels/voxel_match.h"

namespace pomona::test {

TEST_F(DeviceTest, VoxelGridMatchesReferenceForABatch) {
  ForEachBackend([&] {
    const uint64_t seed = FreshSeed();
    auto data = RandomSegments(seed, {{1500, 40, 1}, {3000}, {0, 700}}, 0.1f);
    CloudLayout L = CloudLayout::Build(data.segs_per_image, data.capacity, data.ids);
    auto LB = CloudLayoutBuffers::Upload(ctx, L).value();
    auto op = VoxelGrid::Create(ctx).value();
    auto ws = op.MakeWorkspace(LB).value();
    auto in = Upload(ctx, data.pts4);
    auto out = PoisonedBuffer(ctx, L.slots * 4), counts = PoisonedBuffer(ctx, LB.nsegs);
    auto s = Stream::Create(ctx).value();
    ASSERT_TRUE(op.Record(*s, LB, ws, *in, *out, *counts).ok());
    // native: one host task; a GPU's schedule compacts in three passes over chunks
    EXPECT_EQ(s->dispatches(), ctx->native() ? 1u : ctx->gpu_schedule() ? 5u : 3u);
    ASSERT_TRUE(s->Run().ok());
    auto got = Download(*out, L.slots * 4);
    auto cnt = ReadVec<uint32_t>(*counts, LB.nsegs);
    for (uint32_t j = 0; j < LB.nsegs; ++j) {
      const auto& sg = L.segs[j];
      auto ref = VoxelGrid::Reference(data.pts4.data() + 4 * sg.start, sg.capacity, 0.0005f);
      ASSERT_EQ(cnt[j], ref.size()) << "segment " << j << " seed " << seed;
      ExpectSameVoxels(got.data() + 4 * sg.start, cnt[j], ref, 1e-6f);
    }
  });
}

// The native CPU backend writes the same voxels as the Vulkan device, slot for slot: each
// segment's voxels in its first slots, ordered by the first slot of each voxel.
TEST_F(DeviceTest, VoxelGridNativeMatchesVulkanSlotForSlot) {
  const uint64_t seed = FreshSeed();
  auto data = RandomSegments(seed, {{2000, 3, 0}, {900, 4000}}, 0.1f);
  CloudLayout L = CloudLayout::Build(data.segs_per_image, data.capacity, data.ids);
  std::vector<std::vector<float>> out;
  std::vector<std::vector<uint32_t>> cnt;
  for (const auto& c : {SharedContext(), NativeContext()}) {
    auto LB = CloudLayoutBuffers::Upload(c, L).value();
    auto op = VoxelGrid::Create(c).value();
    auto ws = op.MakeWorkspace(LB).value();
    auto in = Upload(c, data.pts4);
    auto o = PoisonedBuffer(c, L.slots * 4), counts = PoisonedBuffer(c, LB.nsegs);
    auto s = Stream::Create(c).value();
    ASSERT_TRUE(op.Record(*s, LB, ws, *in, *o, *counts).ok());
    ASSERT_TRUE(s->Run().ok());
    out.push_back(Download(*o, L.slots * 4));
    cnt.push_back(ReadVec<uint32_t>(*counts, L.segs.size()));
  }
  for (uint32_t j = 0; j < L.segs.size(); ++j) {
    ASSERT_EQ(cnt[1][j], cnt[0][j]) << "segment " << j << " seed " << seed;
    for (uint32_t k = 0; k < 4 * cnt[0][j]; ++k) {
      const size_t i = 4 * size_t(L.segs[j].start) + k;
      // Both backends compute (floor(p * inv) + offset) * leaf with the same operations; the one
      // division, the offset's by the voxel's count, may differ by 2.5 ulp on a Vulkan driver
      // (its stated precision), which the sum with the cell index can turn into one ulp of the
      // sum: so two ulps of the centroid, and 1e-7 m near zero.
      const float tol = std::max(1e-7f, 2.f * (std::nextafter(std::fabs(out[0][i]), INFINITY) - std::fabs(out[0][i])));
      ASSERT_NEAR(out[1][i], out[0][i], tol) << "segment " << j << " voxel " << k / 4 << " seed " << seed;
    }
  }
}

// On a GPU's schedule the compaction's chunk passes are the ones that run (timestamp labels).
TEST_F(DeviceTest, VoxelGridGpuScheduleIsTheOneThatRuns) {
  auto gpu = SharedContext()->gpu_schedule() ? SharedContext() : OtherScheduleContext();
  if (!gpu->caps().timestamps) POMONA_SKIP_LACKING("timestamp queries on the compute queue");
  const uint64_t seed = FreshSeed();
  auto data = RandomSegments(seed, {{2500, 30}}, 0.1f);
  CloudLayout L = CloudLayout::Build(data.segs_per_image, data.capacity, data.ids);
  auto LB = CloudLayoutBuffers::Upload(gpu, L).value();
  auto op = VoxelGrid::Create(gpu).value();
  auto ws = op.MakeWorkspace(LB).value();
  auto in = Upload(gpu, data.pts4);
  auto out = PoisonedBuffer(gpu, L.slots * 4), counts = PoisonedBuffer(gpu, LB.nsegs);
  auto s = Stream::Create(gpu, {.timestamps = true}).value();
  ASSERT_TRUE(op.Record(*s, LB, ws, *in, *out, *counts).ok());
  ASSERT_TRUE(s->Run().ok());
  std::vector<std::string> labels;
  for (const auto& t : s->timings()) labels.push_back(t.label);
  EXPECT_EQ(labels, (std::vector<std::string>{"voxel_bounds", "voxel_insert", "voxel_compact_count", "voxel_compact_scan",
                                              "voxel_compact_write"}));
  const auto cnt = ReadVec<uint32_t>(*counts, LB.nsegs);
  for (uint32_t j = 0; j < LB.nsegs; ++j) {
    const auto ref = VoxelGrid::Reference(data.pts4.data() + 4 * L.segs[j].start, L.segs[j].capacity, 0.0005f);
    EXPECT_EQ(cnt[j], ref.size()) << "segment " << j << " seed " << seed;
  }
}

}  // namespace pomona::test
