#include "kernels/cloud/centre.h"

#include "tests/harness.h"
#include "tests/kernels/cloud_test_util.h"

namespace pomona::test {

TEST_F(DeviceTest, CentreMatchesReferenceAndDropsSmallFruitlets) {
  ForEachBackend([&] {
    const uint64_t seed = FreshSeed();
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> u(0.f, 1.f);
    auto data = RandomSegments(seed, {{800, 60, 1700}, {40}, {3000, 2, 52}});
    CloudLayout L = CloudLayout::Build(data.segs_per_image, data.capacity, data.ids);
    std::vector<uint32_t> keep(L.slots);
    for (auto& k : keep) k = u(rng) < 0.9f;
    std::vector<uint32_t> kept(L.segs.size(), 0);
    for (uint32_t j = 0; j < L.segs.size(); ++j)
      for (uint32_t e = 0; e < L.segs[j].capacity; ++e) kept[j] += keep[L.segs[j].start + e];
    auto LB = CloudLayoutBuffers::Upload(ctx, L).value();
    auto op = Centre::Create(ctx, 50).value();
    auto pts = Upload(ctx, data.pts4);
    auto dkeep = UploadVec(ctx, keep), dkept = UploadVec(ctx, kept);
    auto opts = PoisonedBuffer(ctx, L.slots * 4), oinst = PoisonedBuffer(ctx, L.slots),
         segout = PoisonedBuffer(ctx, LB.nsegs * 4), imgout = PoisonedBuffer(ctx, LB.nimages * 4);
    auto s = Stream::Create(ctx).value();
    ASSERT_TRUE(op.Record(*s, LB, *pts, *dkeep, *dkept, *opts, *oinst, *segout, *imgout).ok());
    EXPECT_EQ(s->dispatches(), ctx->native() || !ctx->gpu_schedule() ? 1u : 3u);
    ASSERT_TRUE(s->Run().ok());
    auto gp = Download(*opts, L.slots * 4);
    auto gi = ReadVec<int32_t>(*oinst, L.slots);
    auto gs = ReadVec<uint32_t>(*segout, LB.nsegs * 4);
    auto gimg = Download(*imgout, LB.nimages * 4);
    for (uint32_t im = 0; im < LB.nimages; ++im) {
      const auto& I = L.images[im];
      auto ref = Centre::Reference(L.segs, I.first_seg, I.seg_count, data.pts4.data(), keep.data(), 50);
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(gimg[4 * im + a], ref.offset[a], 1e-6) << "image " << im;
      ASSERT_EQ(uint32_t(gimg[4 * im + 3]), ref.points.size());
      for (uint32_t j = 0; j < I.seg_count; ++j) EXPECT_EQ(gs[4 * (I.first_seg + j) + 2], ref.has_cloud[j]);
      for (size_t k = 0; k < ref.points.size(); ++k) {
        const size_t o = I.slot_start + k;
        for (int a = 0; a < 3; ++a) ASSERT_NEAR(gp[4 * o + a], ref.points[k][a], 1e-6) << "point " << k;
        ASSERT_EQ(gi[o], ref.instance[k]);
      }
    }
    // the 40-, 2- and 60*0.9-point fruitlets: 40 and 2 have no cloud
    EXPECT_EQ(gs[4 * 3 + 2], 0u);
    EXPECT_EQ(gs[4 * 5 + 2], 0u);
    EXPECT_EQ(gimg[4 * 1 + 3], 0.f);
  });
}

// On a GPU's schedule the three passes are the ones that run (timestamp labels), and they agree
// with the reference as the one-pass kernel does.
TEST_F(DeviceTest, CentreGpuScheduleIsTheOneThatRuns) {
  auto gpu = SharedContext()->gpu_schedule() ? SharedContext() : OtherScheduleContext();
  if (!gpu->caps().timestamps) POMONA_SKIP_LACKING("timestamp queries on the compute queue");
  const uint64_t seed = FreshSeed();
  auto data = RandomSegments(seed, {{700, 20, 90}, {300}});
  CloudLayout L = CloudLayout::Build(data.segs_per_image, data.capacity, data.ids);
  std::vector<uint32_t> keep(L.slots, 1u), kept(L.segs.size());
  for (uint32_t j = 0; j < L.segs.size(); ++j) kept[j] = L.segs[j].capacity;
  auto LB = CloudLayoutBuffers::Upload(gpu, L).value();
  auto op = Centre::Create(gpu, 50).value();
  auto pts = Upload(gpu, data.pts4);
  auto dkeep = UploadVec(gpu, keep), dkept = UploadVec(gpu, kept);
  auto opts = PoisonedBuffer(gpu, L.slots * 4), oinst = PoisonedBuffer(gpu, L.slots),
       segout = PoisonedBuffer(gpu, LB.nsegs * 4), imgout = PoisonedBuffer(gpu, LB.nimages * 4);
  auto s = Stream::Create(gpu, {.timestamps = true}).value();
  ASSERT_TRUE(op.Record(*s, LB, *pts, *dkeep, *dkept, *opts, *oinst, *segout, *imgout).ok());
  ASSERT_TRUE(s->Run().ok());
  std::vector<std::string> labels;
  for (const auto& t : s->timings()) labels.push_back(t.label);
  EXPECT_EQ(labels, (std::vector<std::string>{"centre_sums", "centre_offsets", "centre_pack"}));
  const auto gimg = Download(*imgout, LB.nimages * 4);
  for (uint32_t im = 0; im < LB.nimages; ++im) {
    const auto& I = L.images[im];
    const auto ref = Centre::Reference(L.segs, I.first_seg, I.seg_count, data.pts4.data(), keep.data(), 50);
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(gimg[4 * im + a], ref.offset[a], 1e-6) << "image " << im << " seed " << seed;
  }
}

}  // namespace pomona::test
