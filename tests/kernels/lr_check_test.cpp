#include "kernels/stereo/lr_check.h"

#include "tests/harness.h"
#include "tests/kernels/stereo_test_util.h"

namespace pomona::test {

TEST_F(DeviceTest, LrCheckMatchesReference) {
  ForEachBackend([&] {
    const int w = 211, h = 67, count = 2;
    const uint64_t seed = FreshSeed();
    std::mt19937_64 rng(seed);
    std::vector<float> left, right;
    for (int i = 0; i < count; ++i) {
      auto l = SyntheticDisparity(w, h, seed + 2 * i, 0.1f);
      // A right view made from the left one, then disturbed so some pixels disagree.
      std::vector<float> r(l.size(), 0.f);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const float d = l[y * w + x];
          if (!(d > 0 && d < 1e30f)) continue;
          const int xr = int(std::floor(x - d + 0.5f));
          if (xr >= 0) r[y * w + xr] = d + std::uniform_real_distribution<float>(-1.6f, 1.6f)(rng);
        }
      left.insert(left.end(), l.begin(), l.end());
      right.insert(right.end(), r.begin(), r.end());
    }
    // Exact ties: |d - dR| == 1 must pass.
    left[5 * w + 100] = 30.f;
    right[5 * w + 70] = 31.f;
    std::vector<float> ref(left.size());
    for (int i = 0; i < count; ++i)
      LrCheck::Reference(left.data() + i * w * h, right.data() + i * w * h, ref.data() + i * w * h, w, h);
    EXPECT_EQ(ref[5 * w + 100], 30.f);
    auto op = LrCheck::Create(ctx).value();
    auto dl = Upload(ctx, left), dr = Upload(ctx, right), out = PoisonedBuffer(ctx, left.size());
    auto s = Stream::Create(ctx).value();
    ASSERT_TRUE(op.Record(*s, *dl, *dr, *out, w, h, count).ok());
    EXPECT_EQ(s->dispatches(), 1u);
    ASSERT_TRUE(s->Run().ok());
    auto got = Download(*out, left.size());
    size_t kept = 0;
    for (size_t i = 0; i < got.size(); ++i) {
      ASSERT_EQ(got[i], ref[i]) << "pixel " << i << " seed " << seed;
      kept += got[i] > 0;
    }
    EXPECT_GT(kept, got.size() / 4);
    EXPECT_LT(kept, got.size() * 9 / 10);
  });
}

}  // namespace pomona::test
