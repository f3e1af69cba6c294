#include "kernels/cloud/backproject.h"

#include "tests/harness.h"
#include "tests/kernels/cloud_test_util.h"

namespace pomona::test {

TEST_F(DeviceTest, BackprojectMatchesReferenceForABatch) {
  ForEachBackend([&] {
    const uint64_t seed = FreshSeed();
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> u(0.f, 1.f);
    const int w = 160, h = 120, nimg = 2;
    // disparities 150..800 px (0.13-0.7 m at f=1740, B=0.06) plus invalid and too-far pixels
    std::vector<float> disp(size_t(w) * h * nimg);
    for (auto& d : disp) {
      const float r = u(rng);
      d = r < 0.05f ? 0.f : (r < 0.08f ? -1.f : (r < 0.12f ? 60.f + 40.f * u(rng) : 150.f + 650.f * u(rng)));
    }
    CloudLayout L = CloudLayout::Build({2, 1}, {700, 333, 1200}, {5, 9, 2});
    for (int i = 0; i < nimg; ++i) {
      auto& im = L.images[i];
      im.fx = 1739.84f + i, im.fy = 1739.84f + 2 * i, im.cx = 79.5f, im.cy = 61.2f;
      im.baseline = 0.0602f, im.doffs = i ? 1.5f : 0.f, im.zmax = 1.0f;
      // Image 1 packs only rows [3, h - 2): its pixels elsewhere are dropped.
      im.width = w, im.row_begin = i ? 3 : 0, im.row_end = i ? h - 2 : h, im.disp_offset = uint32_t(i * w * h);
    }
    std::vector<uint32_t> pix(L.slots);
    for (auto& p : pix) p = uint32_t(u(rng) * (w * h - 1));
    pix[3] = w * h + 5;  // out of the image: dropped
    auto LB = CloudLayoutBuffers::Upload(ctx, L).value();
    auto op = Backproject::Create(ctx).value();
    auto dpix = UploadVec(ctx, pix);
    auto ddisp = Upload(ctx, disp);
    auto pts = PoisonedBuffer(ctx, L.slots * 4);
    auto s = Stream::Create(ctx).value();
    ASSERT_TRUE(op.Record(*s, LB, *dpix, *ddisp, *pts).ok());
    EXPECT_EQ(s->dispatches(), 1u);
    ASSERT_TRUE(s->Run().ok());
    auto got = Download(*pts, L.slots * 4);
    std::vector<float> ref(L.slots * 4, 0.f);
    size_t live = 0;
    for (uint32_t i = 0; i < L.slots; ++i) {
      const auto& im = L.images[L.segs[L.seg_of[i]].image];
      float xyz[3];
      // The reference reads the image's packed rows at their own offsets: a plain full-image index.
      const bool packed = pix[i] >= im.row_begin * im.width && pix[i] < im.row_end * im.width;
      const float d = packed ? disp[im.disp_offset + pix[i] - im.row_begin * im.width] : 0.f;
      if (Backproject::Reference(im, d, pix[i], xyz)) {
        ref[4 * i] = xyz[0], ref[4 * i + 1] = xyz[1], ref[4 * i + 2] = xyz[2], ref[4 * i + 3] = 1.f;
        ++live;
      }
      ASSERT_EQ(got[4 * i + 3], ref[4 * i + 3]) << "slot " << i << " seed " << seed;
    }
    EXPECT_GT(live, L.slots / 2);
    EXPECT_LT(live, L.slots);
    EXPECT_TRUE(WithinRel(got, ref, 1e-6)) << "seed " << seed;
  });
}

}  // namespace pomona::test
