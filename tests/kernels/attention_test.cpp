#include "kernels/match/attention.h"

#include "tests/harness.h"
#include "tests/kernels/sparse_test_util.h"

namespace pomona::test {

class AttentionTest : public DeviceTest, public ::testing::WithParamInterface<bool> {};

// The model's T = 12 and, laid out with fewer rows per image (a batch of small clusters), N = 5.
TEST_P(AttentionTest, MatchesReference) {
  ForEachBackend([&] {
   for (const uint32_t N : {12u, 5u}) {
    const bool cross = GetParam();
    const uint32_t D = 256, H = 8, T = N, P = 37;
    const uint64_t seed = FreshSeed();
    std::mt19937_64 rng(seed);
    std::vector<uint32_t> counts(P * 2);
    for (auto& c : counts) c = rng() % (T + 1);
    counts[0] = 0;  // an image without fruitlets
    counts[3] = T;
    auto qkv = Random(uint64_t{P} * 2 * T * 3 * D, seed + 1, -2.f, 2.f);
    std::vector<float> ref;
    Attention::Reference(qkv, counts, P, D, H, T, cross, ref);
    auto op = Attention::Create(ctx, D, H, 12, cross).value();
    auto dq = Upload(ctx, qkv);
    auto dc = UploadVec(ctx, counts);
    auto out = PoisonedBuffer(ctx, ref.size());
    auto s = Stream::Create(ctx).value();
    op.Record(*s, *dq, *dc, *out, P, N).value();
    ASSERT_TRUE(s->Run().ok());
    EXPECT_TRUE(WithinRel(Download(*out, ref.size()), ref, 1e-5)) << "seed " << seed << ", N " << N;
   }
  });
}

INSTANTIATE_TEST_SUITE_P(Modes, AttentionTest, ::testing::Values(false, true));

}  // namespace pomona::test
