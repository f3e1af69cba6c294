// The bilateral filter's host reference against the OpenCV function it replaces (the device is
// held to the reference in bilateral_test.cpp, which travels with the lean core).
#include <opencv2/imgproc.hpp>

#include "kernels/stereo/bilateral.h"
#include "tests/harness.h"
#include "tests/kernels/stereo_test_util.h"

namespace pomona::test {

class BilateralOpenCvTest : public ::testing::TestWithParam<std::pair<int, int>> {};

// Valid-only images: the reference is cv::bilateralFilter(CV_32F, 15, 1, 10) itself.
TEST_P(BilateralOpenCvTest, ReferenceMatchesOpenCvOnValidImages) {
  const auto [w, h] = GetParam();
  const uint64_t seed = FreshSeed();
  auto img = SyntheticDisparity(w, h, seed);
  cv::Mat1f src(h, w, img.data()), ref;
  cv::bilateralFilter(src, ref, 15, 1.0, 10.0);
  std::vector<float> refv(ref.begin(), ref.end()), cpu(img.size(), std::numeric_limits<float>::quiet_NaN());
  Bilateral::Reference(img.data(), cpu.data(), w, h);
  EXPECT_TRUE(WithinRel(cpu, refv, 1e-6)) << "seed " << seed;
  EXPECT_LT(MaxDiff(cpu, refv, std::vector<bool>(cpu.size(), true)), 2e-4) << "seed " << seed;
}

INSTANTIATE_TEST_SUITE_P(Sizes, BilateralOpenCvTest,
                         ::testing::Values(std::pair{8, 8}, std::pair{97, 61}, std::pair{160, 121}));

// At valid pixels the reference's invalid-pixel rule is what OpenCV computes when the invalid
// pixels are NaN.
TEST(BilateralOpenCv, InvalidPixelRuleIsOpenCvsWithNaN) {
  const int w = 123, h = 77;
  const uint64_t seed = FreshSeed();
  auto img = SyntheticDisparity(w, h, seed, 0.2f);
  std::vector<float> cpu(img.size(), std::numeric_limits<float>::quiet_NaN());
  Bilateral::Reference(img.data(), cpu.data(), w, h);
  cv::Mat1f nan_img(h, w);
  std::vector<bool> valid(img.size());
  for (size_t i = 0; i < img.size(); ++i) {
    valid[i] = ValidDisparity(img[i]);
    nan_img(int(i / w), int(i % w)) = valid[i] ? img[i] : std::numeric_limits<float>::quiet_NaN();
  }
  cv::Mat1f ref;
  cv::bilateralFilter(nan_img, ref, 15, 1.0, 10.0);
  std::vector<float> refv(ref.begin(), ref.end());
  EXPECT_LT(MaxDiff(cpu, refv, valid), 2e-4) << "seed " << seed;
}

}  // namespace pomona::test
