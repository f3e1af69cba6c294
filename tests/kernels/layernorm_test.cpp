#include "kernels/nn/layernorm.h"

#include "tests/harness.h"

namespace pomona::test {
namespace {

class LayerNormTest : public DeviceTest, public ::testing::WithParamInterface<std::tuple<uint64_t, uint32_t>> {};

double RunLayerNorm(const std::shared_ptr<Context>& ctx, uint64_t rows, uint32_t D, uint64_t seed) {
  // Offset inputs: LayerNorm must subtract the mean, not assume it is zero.
  auto x = Random(rows * D, seed, 2.f, 5.f), g = Random(D, seed + 1, 0.5f, 1.5f), b = Random(D, seed + 2);
  std::vector<float> ref(rows * D);
  LayerNorm::Reference(x.data(), g.data(), b.data(), ref.data(), rows, D);
  auto op = LayerNorm::Create(ctx, D).value();
  auto dx = Upload(ctx, x), dg = Upload(ctx, g), db = Upload(ctx, b), dy = PoisonedBuffer(ctx, rows * D);
  auto s = Stream::Create(ctx).value();
  op.Record(*s, *dx, *dg, *db, *dy, rows).value();
  EXPECT_TRUE(s->Run().ok());
  return RelError(Download(*dy, rows * D), ref);
}

// Tolerance 1e-5 relative: the mean and variance are D-term fp32 sums (a tree over a workgroup
// on GPUs, sequential per row on CPU drivers) against the reference's double sums, ~sqrt(D) *
// 2^-24 relative (3e-7 at D = 512), inversesqrt a few ulps, the inputs offset by 2-5 so that
// the mean's cancellation costs ~3 bits more: ~3e-6 at worst.
TEST_P(LayerNormTest, MatchesReference) {
  ForEachBackend([&] {
    auto [rows, D] = GetParam();
    const uint64_t seed = FreshSeed();
    EXPECT_TRUE(ErrorWithin(RunLayerNorm(ctx, rows, D, seed), 1e-5)) << "seed " << seed;
  });
}

INSTANTIATE_TEST_SUITE_P(Shapes, LayerNormTest,
                         ::testing::Combine(::testing::Values(1, 63, 65, 1000), ::testing::Values(1, 7, 256, 512)));

TEST_F(DeviceTest, LayerNormSplitsAcrossBindings) {
  auto small = SmallRangeContext(8 * 1024);
  EXPECT_TRUE(ErrorWithin(RunLayerNorm(small, 100, 256, FreshSeed()), 1e-5));  // 100 KiB in 8 KiB chunks
  EXPECT_TRUE(small->validation_messages().empty());
}

}  // namespace
}  // namespace pomona::test
