#include "kernels/sparse/downsample.h"

#include "tests/harness.h"
#include "tests/kernels/sparse_test_util.h"

namespace pomona::test {

class DownsampleTest : public DeviceTest, public ::testing::WithParamInterface<int32_t> {};

TEST_P(DownsampleTest, MatchesReference) {
  ForEachBackend([&] {
    const int32_t s_in = GetParam(), s_out = 2 * s_in;
    const uint64_t seed = FreshSeed();
    auto in = RandomCoords(20000, 16, 24 * s_in, s_in, seed);
    auto ref = Downsample::Reference(in, s_out);
    auto op = Downsample::Create(ctx, in.size()).value();
    auto dc = UploadVec(ctx, in);
    auto counts = Counts(ctx, {uint32_t(in.size())});
    auto oc = Buffer::Create(ctx, in.size() * 16).value();
    auto table = Buffer::Create(ctx, HashCapacity(in.size()) * 4).value();
    auto status = CoordHash::CreateStatus(ctx).value();
    auto s = Stream::Create(ctx).value();
    op.Record(*s, SparseLevel{dc.get(), nullptr, counts.get(), 0, in.size()},
              SparseLevel{oc.get(), table.get(), counts.get(), 1, in.size(), s_out}, *status).value();
    ASSERT_TRUE(s->Run().ok());
    ASSERT_TRUE(CoordHash::CheckStatus(*status).ok());
    const uint32_t m = ReadVec<uint32_t>(*counts, 2)[1];
    ASSERT_EQ(m, ref.size());
    EXPECT_EQ(ReadVec<Coord>(*oc, m), ref) << "seed " << seed;
  });
}

INSTANTIATE_TEST_SUITE_P(Strides, DownsampleTest, ::testing::Values(1, 2, 8));

}  // namespace pomona::test
