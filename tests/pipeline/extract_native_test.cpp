// Cloud extraction (pipeline/clouds/extract.h) on the native CPU backend against the Vulkan
// device: the same synthetic images give the same clouds (per-fruitlet counts at every stage,
// the image offsets, and every point, in order, within 1e-6 m).
#include <cmath>
#include <random>

#include "pipeline/clouds/extract.h"
#include "tests/harness.h"

namespace pomona::test {
namespace {

// Fruitlet-like spheres in front of a plane at 0.6 m: disparity fx B / z with 0.3 px noise,
// flying pixels (outliers), holes, a patch of background in each mask (the median filter's
// work) and one tiny mask without a cloud.
ExtractImage SynthImage(std::mt19937_64& rng, int w, int h, int fruitlets, double doffs) {
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<float> g(0.f, 0.3f);
  ExtractImage im;
  im.camera = {1740.0, 1741.5, w / 2.0 - 0.5, h / 2.0 + 0.25, 0.0602, doffs};
  const double fb = im.camera.fx * im.camera.baseline;
  im.disparity = cv::Mat1f(h, w, float(fb / 0.6 - doffs));
  for (int k = 0; k < fruitlets; ++k) {
    const double z0 = 0.25 + 0.2 * u(rng), r = 0.004 + 0.005 * u(rng), R = im.camera.fx * r / z0;
    const int u0 = int(R + u(rng) * (w - 2 * R)), v0 = int(R + u(rng) * (h - 2 * R));
    std::vector<uint32_t> px;
    for (int v = std::max(0, int(v0 - R)); v <= std::min(h - 1, int(v0 + R)); ++v)
      for (int x = std::max(0, int(u0 - R)); x <= std::min(w - 1, int(u0 + R)); ++x) {
        const double rho = std::hypot(x - u0, v - v0) * z0 / im.camera.fx;
        if (rho >= r) continue;
        const double z = z0 - std::sqrt(r * r - rho * rho);
        const double q = u(rng);
        float d = float(fb / z - doffs) + g(rng);
        if (q < 0.03) d *= 0.9f;                   // flying pixel, a few cm behind
        else if (q < 0.04) d = q < 0.035 ? 0.f : NAN;  // hole
        im.disparity(v, x) = d;
        px.push_back(uint32_t(v * w + x));
      }
    const int bu = std::min(w - 12, u0 + int(R) + 2), bv = std::min(h - 12, v0);
    for (int v = bv; v < bv + 12; ++v)
      for (int x = bu; x < bu + 12; ++x) px.push_back(uint32_t(v * w + x));  // background at 0.6 m
    im.mask_ids.push_back(10 + k);
    im.pixels.push_back(std::move(px));
  }
  im.mask_ids.push_back(99);
  im.pixels.push_back({uint32_t(3 * w + 3), uint32_t(3 * w + 4), uint32_t(4 * w + 3)});
  return im;
}

}  // namespace

TEST_F(DeviceTest, ExtractionNativeMatchesVulkan) {
  const uint64_t seed = FreshSeed();
  std::mt19937_64 rng(seed);
  const std::vector<ExtractImage> images = {SynthImage(rng, 320, 240, 5, 0.0), SynthImage(rng, 256, 200, 3, 1.5)};
  auto run = [&](const std::shared_ptr<Context>& c) { return CloudExtractor::Create(c).value().Run(images).value(); };
  const auto a = run(SharedContext()), b = run(NativeContext());
  ASSERT_EQ(a.size(), images.size());
  ASSERT_EQ(b.size(), images.size());
  size_t clouds = 0, without = 0, removed_outliers = 0, removed_median = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(b[i].offset.x, a[i].offset.x, 1e-6) << "image " << i << " seed " << seed;
    EXPECT_NEAR(b[i].offset.y, a[i].offset.y, 1e-6) << "image " << i << " seed " << seed;
    EXPECT_NEAR(b[i].offset.z, a[i].offset.z, 1e-6) << "image " << i << " seed " << seed;
    EXPECT_EQ(b[i].total_points, a[i].total_points) << "image " << i << " seed " << seed;
    ASSERT_EQ(b[i].fruitlets.size(), a[i].fruitlets.size());
    for (size_t m = 0; m < a[i].fruitlets.size(); ++m) {
      const auto &fa = a[i].fruitlets[m], &fb = b[i].fruitlets[m];
      SCOPED_TRACE("image " + std::to_string(i) + " mask " + std::to_string(fa.mask_id) + " seed " +
                   std::to_string(seed));
      EXPECT_EQ(fb.mask_id, fa.mask_id);
      EXPECT_EQ(fb.has_cloud, fa.has_cloud);
      EXPECT_EQ(fb.pixels, fa.pixels);
      EXPECT_EQ(fb.backprojected, fa.backprojected);
      EXPECT_EQ(fb.voxels, fa.voxels);
      EXPECT_EQ(fb.after_outliers, fa.after_outliers);
      EXPECT_EQ(fb.kept, fa.kept);
      ASSERT_EQ(fb.points.size(), fa.points.size());
      for (size_t k = 0; k < fa.points.size(); ++k) {
        ASSERT_NEAR(fb.points[k].x, fa.points[k].x, 1e-6) << "point " << k;
        ASSERT_NEAR(fb.points[k].y, fa.points[k].y, 1e-6) << "point " << k;
        ASSERT_NEAR(fb.points[k].z, fa.points[k].z, 1e-6) << "point " << k;
      }
      (fa.has_cloud ? clouds : without) += 1;
      removed_outliers += fa.voxels - fa.after_outliers;
      removed_median += fa.after_outliers - fa.kept;
    }
  }
  // The synthetic scene exercises every stage: clouds, a detection without one, both filters.
  EXPECT_GE(clouds, 6u);
  EXPECT_GE(without, 2u);
  EXPECT_GT(removed_outliers, 0u);
  EXPECT_GT(removed_median, 0u);
}

}  // namespace pomona::test
