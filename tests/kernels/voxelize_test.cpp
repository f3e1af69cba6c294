#include "kernels/sparse/voxelize.h"

#include "tests/harness.h"
#include "tests/kernels/sparse_test_util.h"

namespace pomona::test {

TEST_F(DeviceTest, VoxelizeMatchesFloat64Reference) {
  ForEachBackend([&] {
    const uint64_t seed = FreshSeed();
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const double voxel = 0.03;
    std::vector<std::array<double, 3>> xyz;
    std::vector<int32_t> batch;
    std::vector<std::array<double, 4>> pts;
    for (int b = 0; b < 20; ++b) {
      const int n = 100 + int(rng() % 900);
      for (int i = 0; i < n; ++i) {
        std::array<double, 3> p{u(rng), u(rng) * 0.6, u(rng) * 0.3};
        // Points one float ulp off a voxel boundary (where a 2.5-ulp float division may floor
        // wrongly), exactly representable as a hi + lo float pair.
        auto pair = [](double v, int nudge) {
          float h = float(v);
          if (nudge) h = std::nextafter(h, nudge > 0 ? 1e9f : -1e9f);
          return double(h);
        };
        if (i % 7 == 0) p[0] = pair(double(int(rng() % 60) - 30) * voxel, 1);
        if (i % 11 == 0) p[1] = pair(double(int(rng() % 40) - 20) * voxel, -1);
        if (i % 13 == 0) p[2] = pair(double(int(rng() % 20) - 10) * voxel, 1);
        xyz.push_back(p);
        batch.push_back(b);
        pts.push_back({p[0], p[1], p[2], double(b)});
      }
    }
    auto ref = Voxelize::Reference(pts, voxel);
    std::vector<float> hi, lo;
    Voxelize::SplitPoints(xyz, batch, hi, lo);

    const uint32_t n = uint32_t(xyz.size());
    auto op = Voxelize::Create(ctx, n, voxel).value();
    auto dhi = UploadVec(ctx, hi), dlo = UploadVec(ctx, lo);
    auto counts = Counts(ctx, {});
    auto oc = Buffer::Create(ctx, uint64_t{n} * 16).value();
    auto table = Buffer::Create(ctx, HashCapacity(n) * 4).value();
    auto status = CoordHash::CreateStatus(ctx).value();
    auto s = Stream::Create(ctx).value();
    op.Record(*s, *dhi, dlo.get(), n, SparseLevel{oc.get(), table.get(), counts.get(), 3, n}, *status).value();
    ASSERT_TRUE(s->Run().ok());
    ASSERT_TRUE(CoordHash::CheckStatus(*status).ok());
    const uint32_t m = ReadVec<uint32_t>(*counts, 4)[3];
    {
      auto got = ReadVec<Coord>(*oc, std::min<size_t>(m, ref.size()));
      for (size_t i = 0; i < got.size(); ++i)
        if (!(got[i] == ref[i])) {
          ADD_FAILURE() << "voxel " << i << ": got " << got[i].b << " " << got[i].x << " " << got[i].y << " " << got[i].z
                        << " want " << ref[i].b << " " << ref[i].x << " " << ref[i].y << " " << ref[i].z;
          break;
        }
    }
    ASSERT_EQ(m, ref.size()) << "seed " << seed;
    EXPECT_EQ(ReadVec<Coord>(*oc, m), ref) << "seed " << seed;
    // The level's table finds every voxel at its index.
    auto hash = CoordHash::Create(ctx).value();
    auto q = UploadVec(ctx, ref);
    auto out = Buffer::Create(ctx, uint64_t{m} * 4).value();
    auto s2 = Stream::Create(ctx).value();
    hash.RecordLookup(*s2, *oc, *counts, 3, *table, *q, m, *out, *status).value();
    ASSERT_TRUE(s2->Run().ok());
    auto idx = ReadVec<uint32_t>(*out, m);
    for (uint32_t i = 0; i < m; ++i) ASSERT_EQ(idx[i], i);
  });
}

}  // namespace pomona::test
