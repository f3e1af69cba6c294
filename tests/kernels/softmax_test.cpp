#include "kernels/nn/softmax.h"

#include "tests/harness.h"

namespace pomona::test {
namespace {

class SoftmaxTest : public DeviceTest,
                    public ::testing::WithParamInterface<std::tuple<uint64_t, uint32_t, bool>> {};

double RunSoftmax(const std::shared_ptr<Context>& ctx, uint64_t rows, uint32_t D, bool log, uint64_t seed) {
  auto x = Random(rows * D, seed, -30.f, 30.f);  // wide logits: overflow without max-subtraction
  std::vector<float> ref(rows * D);
  Softmax::Reference(x.data(), ref.data(), rows, D, log);
  auto op = Softmax::Create(ctx, D, log).value();
  auto dx = Upload(ctx, x), dy = PoisonedBuffer(ctx, rows * D);
  auto s = Stream::Create(ctx).value();
  op.Record(*s, *dx, *dy, rows).value();
  EXPECT_TRUE(s->Run().ok());
  return RelError(Download(*dy, rows * D), ref);
}

// Tolerance 1e-5 relative: the max is exact; the sum of D exponentials is fp32 against the
// reference's double (~sqrt(D) * 2^-24), exp and log are within a few ulps on Vulkan drivers
// (the spec allows 3 + 2|x| ulps for exp): ~1e-6 for these rows.
TEST_P(SoftmaxTest, MatchesReference) {
  ForEachBackend([&] {
    auto [rows, D, log] = GetParam();
    const uint64_t seed = FreshSeed();
    EXPECT_TRUE(ErrorWithin(RunSoftmax(ctx, rows, D, log, seed), 1e-5)) << "seed " << seed;
  });
}

INSTANTIATE_TEST_SUITE_P(Shapes, SoftmaxTest,
                         ::testing::Combine(::testing::Values(1, 65, 4096), ::testing::Values(1, 8, 13, 257),
                                            ::testing::Bool()));

TEST_F(DeviceTest, SoftmaxSplitsAcrossBindings) {
  auto small = SmallRangeContext(4 * 1024);
  EXPECT_TRUE(ErrorWithin(RunSoftmax(small, 1000, 13, false, FreshSeed()), 1e-5));
  EXPECT_TRUE(small->validation_messages().empty());
}

}  // namespace
}  // namespace pomona::test
