#include "kernels/cloud/median_filter.h"

#include "tests/harness.h"
#include "tests/kernels/cloud_test_util.h"

namespace pomona::test {

TEST_F(DeviceTest, MedianFilterMatchesDirectMedian) {
  ForEachBackend([&] {
    const uint64_t seed = FreshSeed();
    std::mt19937_64 rng(seed);
    auto data = RandomSegments(seed, {{1000, 1, 2}, {777, 0, 4096}});
    // spread points so the 20 mm test removes some, add repeated values (ties in the median)
    std::uniform_real_distribution<float> u(0.f, 1.f);
    for (size_t i = 0; i < data.pts4.size() / 4; ++i) {
      if (u(rng) < 0.1f) data.pts4[4 * i + 2] += 0.015f + 0.03f * u(rng);
      if (u(rng) < 0.05f && i) data.pts4[4 * i] = data.pts4[4 * (i - 1)];
    }
    CloudLayout L = CloudLayout::Build(data.segs_per_image, data.capacity, data.ids);
    std::vector<uint32_t> counts(data.capacity.begin(), data.capacity.end());
    counts[0] = 998;
    std::vector<uint32_t> keep_in(L.slots);
    for (auto& k : keep_in) k = u(rng) < 0.85f;
    auto LB = CloudLayoutBuffers::Upload(ctx, L).value();
    auto op = MedianFilter::Create(ctx).value();
    auto pts = Upload(ctx, data.pts4);
    auto dcounts = UploadVec(ctx, counts), dkeep = UploadVec(ctx, keep_in);
    auto keep_out = PoisonedBuffer(ctx, L.slots), kept = PoisonedBuffer(ctx, LB.nsegs),
         med = PoisonedBuffer(ctx, LB.nsegs * 4);
    auto s = Stream::Create(ctx).value();
    ASSERT_TRUE(op.Record(*s, LB, *pts, *dcounts, *dkeep, *keep_out, *kept, *med).ok());
    EXPECT_EQ(s->dispatches(), ctx->native() || !ctx->gpu_schedule() ? 1u : 2u);
    ASSERT_TRUE(s->Run().ok());
    auto got = ReadVec<uint32_t>(*keep_out, L.slots);
    auto gkept = ReadVec<uint32_t>(*kept, LB.nsegs);
    auto gmed = Download(*med, LB.nsegs * 4);
    size_t removed = 0;
    for (uint32_t j = 0; j < LB.nsegs; ++j) {
      const auto& sg = L.segs[j];
      std::vector<uint32_t> kin(keep_in.begin() + sg.start, keep_in.begin() + sg.start + counts[j]);
      std::array<float, 3> m{};
      auto ref = MedianFilter::Reference(data.pts4.data() + 4 * sg.start, kin.data(), counts[j], 0.02, &m);
      uint32_t nk = 0, nin = 0;
      for (uint32_t e = 0; e < sg.capacity; ++e) {
        const uint32_t want = e < counts[j] ? ref[e] : 0;
        ASSERT_EQ(got[sg.start + e], want) << "segment " << j << " point " << e << " seed " << seed;
        nk += want;
        nin += e < counts[j] && kin[e];
      }
      removed += nin - nk;
      EXPECT_EQ(gkept[j], nk);
      if (nin) {
        for (int a = 0; a < 3; ++a) EXPECT_EQ(gmed[4 * j + a], m[a]) << "segment " << j << " axis " << a;
      }
    }
    EXPECT_GT(removed, 0u);
  });
}

// The median filter on a GPU's schedule: a workgroup per segment and axis, then every point.
TEST_F(DeviceTest, MedianFilterGpuScheduleIsTheOneThatRuns) {
  auto gpu = SharedContext()->gpu_schedule() ? SharedContext() : OtherScheduleContext();
  if (!gpu->caps().timestamps) POMONA_SKIP_LACKING("timestamp queries on the compute queue");
  const uint64_t seed = FreshSeed();
  auto data = RandomSegments(seed, {{300, 0, 2}, {500, 1, 3}});
  CloudLayout L = CloudLayout::Build(data.segs_per_image, data.capacity, data.ids);
  std::vector<uint32_t> counts(data.capacity.begin(), data.capacity.end()), keep_in(L.slots, 1u);
  auto LB = CloudLayoutBuffers::Upload(gpu, L).value();
  auto op = MedianFilter::Create(gpu).value();
  auto pts = Upload(gpu, data.pts4);
  auto dcounts = UploadVec(gpu, counts), dkeep = UploadVec(gpu, keep_in);
  auto keep_out = PoisonedBuffer(gpu, L.slots), kept = PoisonedBuffer(gpu, LB.nsegs), med = PoisonedBuffer(gpu, LB.nsegs * 4);
  auto s = Stream::Create(gpu, {.timestamps = true}).value();
  ASSERT_TRUE(op.Record(*s, LB, *pts, *dcounts, *dkeep, *keep_out, *kept, *med).ok());
  ASSERT_TRUE(s->Run().ok());
  std::vector<std::string> labels;
  for (const auto& t : s->timings()) labels.push_back(t.label);
  EXPECT_EQ(labels, (std::vector<std::string>{"median_filter_select", "median_filter_apply"}));
  const auto got = ReadVec<uint32_t>(*keep_out, L.slots);
  for (uint32_t j = 0; j < LB.nsegs; ++j) {
    const auto ref = MedianFilter::Reference(data.pts4.data() + 4 * L.segs[j].start, keep_in.data() + L.segs[j].start,
                                             L.segs[j].capacity, 0.02);
    for (uint32_t e = 0; e < L.segs[j].capacity; ++e)
      ASSERT_EQ(got[L.segs[j].start + e], uint32_t(ref[e])) << "segment " << j << " slot " << e << " seed " << seed;
  }
}

}  // namespace pomona::test
