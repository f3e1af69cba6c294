// The depth-discontinuity filter's host reference against OpenCV's morphology (the device is
// held to the reference in discontinuity_test.cpp, which travels with the lean core).
#include <opencv2/imgproc.hpp>

#include "kernels/stereo/discontinuity.h"
#include "tests/harness.h"
#include "tests/kernels/stereo_test_util.h"

namespace pomona::test {

// The reference's mask and closing are those of the METHOD-NOTES formula (in z) and of
// cv::morphologyEx(MORPH_CLOSE, 3x3) on a valid-only image.
TEST(DiscontinuityReference, AgreesWithDepthFormulaAndOpenCvClosing) {
  const int w = 90, h = 70;
  auto d = SyntheticDisparity(w, h, FreshSeed());
  std::vector<float> out(d.size());
  std::vector<uint8_t> mask;
  Discontinuity::Reference(d.data(), out.data(), w, h, 0.01f, &mask);
  cv::Mat1f z(h, w);
  for (int i = 0; i < w * h; ++i) z(i / w, i % w) = 1.0f / d[i];
  cv::Mat1f dil, ero;
  cv::dilate(z, dil, cv::Mat());
  cv::erode(z, ero, cv::Mat());
  cv::Mat1b m(h, w);
  int disagreements = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double zz = z(y, x);
      const bool f = std::max(dil(y, x) - zz, zz - ero(y, x)) / zz > 0.01;
      m(y, x) = f ? 255 : 0;
      disagreements += f != bool(mask[y * w + x]);
    }
  // Only floating-point ties may differ between the z and d forms.
  EXPECT_LE(disagreements, 2);
  cv::Mat1b closed;
  cv::morphologyEx(m, closed, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
  int diff = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) diff += (closed(y, x) != 0) != (out[y * w + x] == 0.f);
  EXPECT_LE(diff, 18);  // a tie can flip at most the 3x3 closing around it
}

}  // namespace pomona::test
