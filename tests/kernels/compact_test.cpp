#include "kernels/sparse/compact.h"

#include "tests/harness.h"
#include "tests/kernels/sparse_test_util.h"

namespace pomona::test {

class CompactTest : public DeviceTest, public ::testing::WithParamInterface<uint32_t> {};

TEST_P(CompactTest, MatchesReference) {
  ForEachBackend([&] {
    const uint32_t n = GetParam(), C = 5;
    const uint64_t seed = FreshSeed();
    auto coords = RandomCoords(n, 4, 1000, 1, seed);
    auto feat = Random(uint64_t{n} * C, seed + 1);
    std::mt19937_64 rng(seed + 2);
    std::vector<uint32_t> flags(n);
    for (auto& f : flags) f = (rng() % 3) != 0;
    std::vector<Coord> rc;
    std::vector<float> rf;
    std::vector<uint32_t> rr;
    const uint32_t kept = Compact::Reference(flags, coords, feat, C, rc, rf, rr);

    auto op = Compact::Create(ctx, C).value();
    auto dflags = UploadVec(ctx, flags), dc = UploadVec(ctx, coords), df = UploadVec(ctx, feat);
    auto counts = Counts(ctx, {n, 0});
    auto oc = Buffer::Create(ctx, std::max<uint64_t>(n, 1) * 16).value();
    auto of = PoisonedBuffer(ctx, std::max<uint64_t>(uint64_t{n} * C, 4));
    auto ranks = Buffer::Create(ctx, std::max<uint64_t>(n, 4) * 4).value();
    auto blocks = Buffer::Create(ctx, op.BlockCount(n) * 4).value();
    CompactArgs a;
    a.flags = dflags.get();
    a.counts = counts.get();
    a.in_slot = 0;
    a.out_slot = 1;
    a.capacity = n;
    a.src_coords = dc.get();
    a.dst_coords = oc.get();
    a.src_feat = df.get();
    a.dst_feat = of.get();
    a.ranks = ranks.get();
    a.blocks = blocks.get();
    auto s = Stream::Create(ctx).value();
    op.Record(*s, a).value();
    ASSERT_TRUE(s->Run().ok());
    EXPECT_EQ(ReadVec<uint32_t>(*counts, 2)[1], kept);
    EXPECT_EQ(ReadVec<Coord>(*oc, kept), rc) << "seed " << seed;
    EXPECT_EQ(Download(*of, uint64_t{kept} * C), rf);
    EXPECT_EQ(ReadVec<uint32_t>(*ranks, n), rr);
  });
}

INSTANTIATE_TEST_SUITE_P(Sizes, CompactTest, ::testing::Values(1, 1023, 1024, 1025, 70001));

}  // namespace pomona::test
