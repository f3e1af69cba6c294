#include "kernels/sparse/voxel_pool.h"

#include "tests/harness.h"
#include "tests/kernels/sparse_test_util.h"

namespace pomona::test {

TEST_F(DeviceTest, VoxelPoolMatchesReference) {
  ForEachBackend([&] {
    const uint64_t seed = FreshSeed();
    const uint32_t C = 256, F = 40;
    // Batches 0..F-2 only: fruitlet F-1 has no voxels and must pool to zeros.
    auto coords = RandomCoords(5000, F - 1, 12 * 16, 16, seed);
    auto x = Random(coords.size() * C, seed + 1);
    std::vector<uint32_t> rows(F);
    for (uint32_t f = 0; f < F; ++f) rows[f] = (f * 7) % F + F;  // scattered into a padded layout
    std::vector<float> ref(2ull * F * C, 0.f);
    VoxelPool::Reference(x, coords, C, F, rows, ref);
    auto op = VoxelPool::Create(ctx, C).value();
    auto dc = UploadVec(ctx, coords), dx = UploadVec(ctx, x), dr = UploadVec(ctx, rows);
    auto counts = Counts(ctx, {uint32_t(coords.size())});
    auto out = Buffer::Create(ctx, 2ull * F * C * 4).value();
    out->Fill(0).value();
    auto s = Stream::Create(ctx).value();
    op.Record(*s, *dx, SparseLevel{dc.get(), nullptr, counts.get(), 0, coords.size()}, F, *dr, *out).value();
    ASSERT_TRUE(s->Run().ok());
    EXPECT_TRUE(WithinRel(Download(*out, ref.size()), ref, 1e-6)) << "seed " << seed;
  });
}

}  // namespace pomona::test
