#include "kernels/stereo/bilateral.h"

#include "tests/harness.h"
#include "tests/kernels/stereo_test_util.h"

namespace pomona::test {
namespace {

std::vector<float> RunGpu(const std::shared_ptr<Context>& ctx, const std::vector<float>& imgs, int w, int h,
                          int count) {
  auto op = Bilateral::Create(ctx).value();
  auto tables = op.Tables(imgs.data(), count, w, h);
  std::unique_ptr<Buffer> lut, scale;
  EXPECT_TRUE(op.Upload(tables, lut, scale).ok());
  auto src = Upload(ctx, imgs);
  auto dst = PoisonedBuffer(ctx, imgs.size());
  auto s = Stream::Create(ctx).value();
  auto st = op.Record(*s, *src, *lut, *scale, *dst, w, h, count);
  EXPECT_TRUE(st.ok()) << (st.ok() ? "" : st.error());
  EXPECT_TRUE(s->Run().ok());
  return Download(*dst, imgs.size());
}

}  // namespace

class BilateralTest : public DeviceTest, public ::testing::WithParamInterface<std::pair<int, int>> {};

// Valid-only images: the device is the host reference (which is cv::bilateralFilter(CV_32F, 15,
// 1, 10): bilateral_opencv_test.cpp).
TEST_P(BilateralTest, MatchesReferenceOnValidImages) {
  ForEachBackend([&] {
    const auto [w, h] = GetParam();
    const uint64_t seed = FreshSeed();
    auto img = SyntheticDisparity(w, h, seed);
    auto out = RunGpu(ctx, img, w, h, 1);
    std::vector<float> cpu(img.size());
    Bilateral::Reference(img.data(), cpu.data(), w, h);
    EXPECT_TRUE(WithinRel(out, cpu, 1e-6)) << "seed " << seed;
    EXPECT_LT(MaxDiff(out, cpu, std::vector<bool>(out.size(), true)), 2e-4) << "seed " << seed;
    // The native backend sums each pixel's taps in the reference's order with its arithmetic
    // (8 pixels at a time where the CPU has AVX2): the same floats.
    if (ctx->native()) EXPECT_EQ(out, cpu) << "seed " << seed;
  });
}

INSTANTIATE_TEST_SUITE_P(Sizes, BilateralTest,
                         ::testing::Values(std::pair{8, 8}, std::pair{97, 61}, std::pair{160, 121}));

// Invalid pixels (0, < 0, NaN, inf): never contribute, stay 0 (the reference's rule, which at
// valid pixels is OpenCV's with the invalid pixels NaN: bilateral_opencv_test.cpp).
TEST_F(DeviceTest, BilateralInvalidPixelRule) {
  ForEachBackend([&] {
    const int w = 123, h = 77;
    const uint64_t seed = FreshSeed();
    auto img = SyntheticDisparity(w, h, seed, 0.2f);
    auto out = RunGpu(ctx, img, w, h, 1);
    std::vector<float> cpu(img.size());
    Bilateral::Reference(img.data(), cpu.data(), w, h);
    EXPECT_TRUE(WithinRel(out, cpu, 1e-6)) << "seed " << seed;
    for (size_t i = 0; i < img.size(); ++i)
      if (!ValidDisparity(img[i])) ASSERT_EQ(out[i], 0.f) << "invalid pixel " << i << " was filled";
  });
}

// Three images of different ranges (one flat, copied as OpenCV does) in one dispatch.
TEST_F(DeviceTest, BilateralBatchOneDispatch) {
  ForEachBackend([&] {
    const int w = 64, h = 48;
    const uint64_t seed = FreshSeed();
    std::vector<float> all;
    for (int i = 0; i < 3; ++i) {
      auto img = i == 1 ? std::vector<float>(size_t(w) * h, 42.5f) : SyntheticDisparity(w, h, seed + i, 0.05f);
      all.insert(all.end(), img.begin(), img.end());
    }
    auto op = Bilateral::Create(ctx).value();
    auto tables = op.Tables(all.data(), 3, w, h);
    std::unique_ptr<Buffer> lut, scale;
    ASSERT_TRUE(op.Upload(tables, lut, scale).ok());
    auto src = Upload(ctx, all);
    auto dst = PoisonedBuffer(ctx, all.size());
    auto s = Stream::Create(ctx).value();
    ASSERT_TRUE(op.Record(*s, *src, *lut, *scale, *dst, w, h, 3).ok());
    EXPECT_EQ(s->dispatches(), 1u);
    ASSERT_TRUE(s->Run().ok());
    auto out = Download(*dst, all.size());
    std::vector<float> ref(all.size());
    for (int i = 0; i < 3; ++i) Bilateral::Reference(all.data() + i * w * h, ref.data() + i * w * h, w, h);
    EXPECT_TRUE(WithinRel(out, ref, 1e-6)) << "seed " << seed;
    for (int i = w * h; i < 2 * w * h; ++i) ASSERT_EQ(out[i], 42.5f);
  });
}

TEST_F(DeviceTest, BilateralRejectsTinyImage) {
  auto op = Bilateral::Create(ctx).value();
  auto b = Buffer::Create(ctx, 64).value();
  auto s = Stream::Create(ctx).value();
  auto st = op.Record(*s, *b, *b, *b, *b, 4, 4, 1);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find("smaller than the filter window"), std::string::npos);
}

}  // namespace pomona::test
