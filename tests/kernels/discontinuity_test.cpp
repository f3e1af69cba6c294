#include "kernels/stereo/discontinuity.h"

#include "tests/harness.h"
#include "tests/kernels/stereo_test_util.h"

namespace pomona::test {

class DiscontinuityTest : public DeviceTest, public ::testing::WithParamInterface<std::pair<int, int>> {};

TEST_P(DiscontinuityTest, MatchesReference) {
  ForEachBackend([&] {
    const auto [w, h] = GetParam();
    const int count = 2;
    const uint64_t seed = FreshSeed();
    std::vector<float> in;
    for (int i = 0; i < count; ++i) {
      auto d = SyntheticDisparity(w, h, seed + i, 0.03f);
      in.insert(in.end(), d.begin(), d.end());
    }
    std::vector<float> ref(in.size());
    for (int i = 0; i < count; ++i)
      Discontinuity::Reference(in.data() + i * w * h, ref.data() + i * w * h, w, h);
    auto op = Discontinuity::Create(ctx).value();
    auto din = Upload(ctx, in), dout = PoisonedBuffer(ctx, in.size());
    auto s = Stream::Create(ctx).value();
    ASSERT_TRUE(op.Record(*s, *din, *dout, w, h, count).ok());
    EXPECT_EQ(s->dispatches(), 1u);
    ASSERT_TRUE(s->Run().ok());
    auto got = Download(*dout, in.size());
    size_t removed = 0;
    for (size_t i = 0; i < got.size(); ++i) {
      ASSERT_EQ(got[i], ref[i]) << "pixel " << i << " seed " << seed;
      removed += (got[i] == 0.f) && in[i] > 0 && in[i] < 1e30f;
    }
    if (w > 32) EXPECT_GT(removed, 0u);
  });
}

INSTANTIATE_TEST_SUITE_P(Sizes, DiscontinuityTest,
                         ::testing::Values(std::pair{1, 1}, std::pair{5, 3}, std::pair{131, 71}));

}  // namespace pomona::test
