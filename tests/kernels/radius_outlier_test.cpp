#include "kernels/cloud/radius_outlier.h"

#include "tests/harness.h"
#include "tests/kernels/cloud_test_util.h"

namespace pomona::test {

TEST_F(DeviceTest, RadiusOutlierMatchesReferenceForABatch) {
  ForEachBackend([&] {
    const uint64_t seed = FreshSeed();
    auto data = RandomSegments(seed, {{900, 25, 1500}, {2000, 300}});
    CloudLayout L = CloudLayout::Build(data.segs_per_image, data.capacity, data.ids);
    // counts below capacity in one segment: the tail slots are not points
    std::vector<uint32_t> counts(data.capacity.begin(), data.capacity.end());
    counts[2] = 1400;
    auto LB = CloudLayoutBuffers::Upload(ctx, L).value();
    auto op = RadiusOutlier::Create(ctx).value();
    auto pts = Upload(ctx, data.pts4);
    auto dcounts = UploadVec(ctx, counts);
    auto keep = PoisonedBuffer(ctx, L.slots);
    auto s = Stream::Create(ctx).value();
    auto ws = op.MakeWorkspace(LB).value();
    ASSERT_TRUE(op.Record(*s, LB, ws, *pts, *dcounts, *keep).ok());
    EXPECT_EQ(s->dispatches(), ctx->native() ? 1u : 2u);
    ASSERT_TRUE(s->Run().ok());
    auto got = ReadVec<uint32_t>(*keep, L.slots);
    size_t kept = 0, total = 0;
    for (uint32_t j = 0; j < LB.nsegs; ++j) {
      const auto& sg = L.segs[j];
      auto ref = RadiusOutlier::Reference(data.pts4.data() + 4 * sg.start, counts[j], 0.002, 20);
      for (uint32_t e = 0; e < sg.capacity; ++e) {
        const uint32_t want = e < counts[j] ? ref[e] : 0;
        ASSERT_EQ(got[sg.start + e], want) << "segment " << j << " point " << e << " seed " << seed;
        kept += want;
        total += e < counts[j];
      }
    }
    EXPECT_GT(kept, total / 10);
    EXPECT_LT(kept, total);
  });
}

}  // namespace pomona::test
