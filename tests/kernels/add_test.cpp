#include "kernels/nn/add.h"

#include "tests/harness.h"

namespace pomona::test {

class AddTest : public DeviceTest, public ::testing::WithParamInterface<uint64_t> {};

TEST_P(AddTest, MatchesReference) {
  ForEachBackend([&] {
    const uint64_t n = GetParam(), seed = FreshSeed();
    auto a = Random(n, seed), b = Random(n, seed + 1);
    std::vector<float> ref(n);
    Add::Reference(a.data(), b.data(), ref.data(), n);
    auto op = Add::Create(ctx).value();
    auto da = Upload(ctx, a), db = Upload(ctx, b), dout = PoisonedBuffer(ctx, n);
    auto s = Stream::Create(ctx).value();
    op.Record(*s, *da, *db, *dout, n).value();
    ASSERT_TRUE(s->Run().ok());
    EXPECT_TRUE(WithinRel(Download(*dout, n), ref, 1e-7)) << "seed " << seed;
  });
}

INSTANTIATE_TEST_SUITE_P(Sizes, AddTest, ::testing::Values(1, 3, 1023, 1024, 1025, 100003));

TEST_F(DeviceTest, AddSplitsAcrossBindings) {
  // A 64 KiB binding cap forces 100000 floats into 7 chunks; the result must be seamless.
  auto small = SmallRangeContext(64 * 1024);
  const uint64_t n = 100000, seed = FreshSeed();
  auto a = Random(n, seed), b = Random(n, seed + 7);
  std::vector<float> ref(n);
  Add::Reference(a.data(), b.data(), ref.data(), n);
  auto op = Add::Create(small).value();
  auto da = Upload(small, a), db = Upload(small, b), dout = PoisonedBuffer(small, n);
  auto s = Stream::Create(small).value();
  op.Record(*s, *da, *db, *dout, n).value();
  EXPECT_GE(s->dispatches(), 7u);
  ASSERT_TRUE(s->Run().ok());
  EXPECT_TRUE(WithinRel(Download(*dout, n), ref, 1e-7));
  EXPECT_TRUE(small->validation_messages().empty());
}

}  // namespace pomona::test
