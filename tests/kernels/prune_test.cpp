#include "kernels/sparse/prune.h"

#include <algorithm>

#include "tests/harness.h"
#include "tests/kernels/sparse_test_util.h"

namespace pomona::test {

TEST_F(DeviceTest, PruneMatchesReference) {
  ForEachBackend([&] {
    const uint64_t seed = FreshSeed();
    const uint32_t C = 32;
    auto coords = RandomCoords(9000, 8, 60, 1, seed);
    auto x = Random(coords.size() * C, seed + 1);
    auto w = Random(C, seed + 2);
    const float c = 0.1f;
    // Keep every logit clear of 0 by more than float rounding can move it (a GPU may fuse or
    // reorder the dot product): nudge rows within 1e-3 of 0 along the largest weight.
    const uint32_t big = uint32_t(std::max_element(w.begin(), w.end(), [](float a, float b) { return std::abs(a) < std::abs(b); }) - w.begin());
    int nudged = 0;
    for (size_t i = 0; i < coords.size(); ++i) {
      double acc = c;
      for (uint32_t k = 0; k < C; ++k) acc += double(w[k]) * x[i * C + k];
      if (std::abs(acc) < 1e-3) x[i * C + big] += float((acc >= 0 ? 2e-3 : -2e-3) / w[big]), ++nudged;
    }
    ::testing::Test::RecordProperty("nudged_rows", nudged);
    std::vector<float> rl, rf;
    std::vector<Coord> rc;
    const uint32_t kept = Prune::Reference(x, coords, w, c, rl, rc, rf);
    ASSERT_GT(kept, 0u);
    ASSERT_LT(kept, coords.size());
    auto op = Prune::Create(ctx, C, coords.size()).value();
    ASSERT_TRUE(op.SetWeights(w, c).ok());
    auto dc = UploadVec(ctx, coords), dx = UploadVec(ctx, x);
    auto counts = Counts(ctx, {uint32_t(coords.size())});
    auto logits = PoisonedBuffer(ctx, coords.size());
    auto oc = Buffer::Create(ctx, coords.size() * 16).value();
    auto of = PoisonedBuffer(ctx, coords.size() * C);
    auto s = Stream::Create(ctx).value();
    op.Record(*s, *dx, SparseLevel{dc.get(), nullptr, counts.get(), 0, coords.size()},
              SparseLevel{oc.get(), nullptr, counts.get(), 1, coords.size()}, *logits, *of).value();
    ASSERT_TRUE(s->Run().ok());
    EXPECT_TRUE(WithinRel(Download(*logits, coords.size()), rl, 1e-5));
    const uint32_t n = ReadVec<uint32_t>(*counts, 2)[1];
    ASSERT_EQ(n, kept) << "seed " << seed;
    EXPECT_EQ(ReadVec<Coord>(*oc, n), rc);
    EXPECT_EQ(Download(*of, uint64_t{n} * C), rf);
  });
}

}  // namespace pomona::test
