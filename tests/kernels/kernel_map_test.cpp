#include "kernels/sparse/kernel_map.h"

#include <algorithm>
#include <set>

#include "kernels/sparse/downsample.h"
#include "tests/harness.h"
#include "tests/kernels/sparse_test_util.h"

namespace pomona::test {

// K=3 at the same level (stride s), K=2 and K=3 from stride s to stride 2s (the encoder's
// downsampling where s is a power of two, else cells of 2s). With `repeat`, some coordinates
// appear twice: the smallest row must win. `range` 30 keeps each batch element within the
// native backend's column index (31 stride-2 cells an axis, at most 2^16 columns); 400 spans
// 401 cells an axis, 160 K columns, which take its per-element hash tables (up to 1024 cells
// an axis); 3000 spans 3001 cells, which take the batch's table.
void CheckKernelMap(const std::shared_ptr<Context>& ctx, bool repeat, int32_t range = 30, int32_t stride = 2) {
  const uint64_t seed = FreshSeed();
  auto in = RandomCoords(8000, 5, range, stride, seed);
  if (repeat) in.insert(in.end(), in.begin(), in.begin() + 100);
  std::vector<Coord> down;
  if ((stride & (stride - 1)) == 0) {
    down = Downsample::Reference(in, 2 * stride);
  } else {
    const int32_t s2 = 2 * stride;
    auto floor_to = [&](int32_t v) { return (v >= 0 ? v / s2 : -((-v + s2 - 1) / s2)) * s2; };
    std::set<Coord> seen;
    for (const Coord& c : in) {
      const Coord d{c.b, floor_to(c.x), floor_to(c.y), floor_to(c.z)};
      if (seen.insert(d).second) down.push_back(d);
    }
  }
  auto hash = CoordHash::Create(ctx).value();
  auto din = UploadVec(ctx, in), dout = UploadVec(ctx, down);
  auto counts = Counts(ctx, {uint32_t(in.size()), uint32_t(down.size())});
  auto table = Buffer::Create(ctx, HashCapacity(in.size()) * 4).value();
  auto status = CoordHash::CreateStatus(ctx).value();
  auto m3 = KernelMap::Create(ctx, 3).value(), m2 = KernelMap::Create(ctx, 2).value();
  auto n3 = Buffer::Create(ctx, in.size() * 27 * 4).value(), n2 = Buffer::Create(ctx, down.size() * 8 * 4).value();
  auto n32 = Buffer::Create(ctx, down.size() * 27 * 4).value();  // K=3 from the coarse rows onto the fine ones
  n3->Fill(0x1234).value();
  n2->Fill(0x1234).value();
  n32->Fill(0x1234).value();
  auto s = Stream::Create(ctx).value();
  hash.RecordInsert(*s, *din, *counts, 0, *table, *status, in.size()).value();
  const SparseLevel fine{din.get(), table.get(), counts.get(), 0, in.size(), stride};
  m3.Record(*s, fine, fine, *n3).value();
  m2.Record(*s, SparseLevel{dout.get(), nullptr, counts.get(), 1, down.size(), 2 * stride}, fine, *n2).value();
  m3.Record(*s, SparseLevel{dout.get(), nullptr, counts.get(), 1, down.size(), 2 * stride}, fine, *n32).value();
  ASSERT_TRUE(s->Run().ok());
  ASSERT_TRUE(CoordHash::CheckStatus(*status).ok());
  EXPECT_EQ(ReadVec<uint32_t>(*n3, in.size() * 27), KernelMap::Reference(in, in, 3, stride)) << "seed " << seed;
  EXPECT_EQ(ReadVec<uint32_t>(*n2, down.size() * 8), KernelMap::Reference(down, in, 2, stride)) << "seed " << seed;
  EXPECT_EQ(ReadVec<uint32_t>(*n32, down.size() * 27), KernelMap::Reference(down, in, 3, stride)) << "seed " << seed;
}

TEST_F(DeviceTest, KernelMapMatchesReference) {
  ForEachBackend([&] { CheckKernelMap(ctx, false); });
}

TEST_F(DeviceTest, KernelMapMatchesReferenceWithRepeatedCoordinates) {
  ForEachBackend([&] { CheckKernelMap(ctx, true); });
}

TEST_F(DeviceTest, KernelMapMatchesReferenceOnLargeBoxes) {
  ForEachBackend([&] {
    CheckKernelMap(ctx, false, 400);
    CheckKernelMap(ctx, true, 400);
  });
}

// A stride that is no power of two: the native backend divides where it otherwise shifts.
TEST_F(DeviceTest, KernelMapMatchesReferenceAtStrideThree) {
  ForEachBackend([&] {
    CheckKernelMap(ctx, false, 45, 3);
    CheckKernelMap(ctx, true, 45, 3);
  });
}

TEST_F(DeviceTest, KernelMapMatchesReferenceOnWideElements) {
  ForEachBackend([&] { CheckKernelMap(ctx, false, 3000); });
}

// Devices with small texel buffers run kernel_map_storage: the same maps.
TEST_F(DeviceTest, KernelMapStorageReadsMatchReference) {
  auto storage = StorageReadsContext();
  ASSERT_FALSE(storage->texel_reads(4));
  CheckKernelMap(storage, true);
  EXPECT_TRUE(storage->validation_messages().empty());
}

// The encoder bounds each level's rows on the host (up to ~3x the voxels): the map covers the
// device's count and leaves the rows past it as they were (Vulkan sizes its passes by that count,
// kernels/sparse/row_grid.h).
TEST_F(DeviceTest, KernelMapStopsAtTheDeviceCount) {
  ForEachBackend([&] {
    const uint64_t seed = FreshSeed();
    auto in = RandomCoords(3000, 5, 20, 1, seed);
    auto hash = CoordHash::Create(ctx).value();
    auto din = UploadVec(ctx, in);
    const uint32_t n = uint32_t(in.size() / 3);  // the level's rows; the host's bound is in.size()
    auto counts = Counts(ctx, {uint32_t(in.size()), n});
    auto table = Buffer::Create(ctx, HashCapacity(in.size()) * 4).value();
    auto status = CoordHash::CreateStatus(ctx).value();
    auto m2 = KernelMap::Create(ctx, 2).value();
    auto nbr = Buffer::Create(ctx, in.size() * 8 * 4).value();
    nbr->Fill(0x1234).value();
    auto s = Stream::Create(ctx).value();
    hash.RecordInsert(*s, *din, *counts, 0, *table, *status, in.size()).value();
    m2.Record(*s, SparseLevel{din.get(), nullptr, counts.get(), 1, in.size(), 2},
              SparseLevel{din.get(), table.get(), counts.get(), 0, in.size(), 1}, *nbr).value();
    ASSERT_TRUE(s->Run().ok());
    const auto got = ReadVec<uint32_t>(*nbr, in.size() * 8);
    const std::vector<Coord> first(in.begin(), in.begin() + n);
    const auto ref = KernelMap::Reference(first, in, 2, 1);
    EXPECT_TRUE(std::equal(ref.begin(), ref.end(), got.begin())) << "seed " << seed;
    EXPECT_TRUE(std::all_of(got.begin() + ref.size(), got.end(), [](uint32_t v) { return v == 0x1234; }))
        << "rows past the count were written; seed " << seed;
  });
}

// A level missing what the op needs (the input's hash table, the counts) or levels whose
// counts live in two buffers are refused with a message naming the op, on every backend.
TEST_F(DeviceTest, KernelMapRefusesIncompleteLevels) {
  ForEachBackend([&] {
    auto coords = Buffer::Create(ctx, 64 * 16).value(), table = Buffer::Create(ctx, HashCapacity(64) * 4).value();
    auto counts = Counts(ctx, {64}), other = Counts(ctx, {64});
    auto nbr = Buffer::Create(ctx, 64 * 27 * 4).value();
    auto m3 = KernelMap::Create(ctx, 3).value();
    auto s = Stream::Create(ctx).value();
    const SparseLevel level{coords.get(), table.get(), counts.get(), 0, 64};
    SparseLevel no_table = level, no_counts = level, elsewhere = level;
    no_table.table = nullptr;
    no_counts.counts = nullptr;
    elsewhere.counts = other.get();
    for (const auto& [out, in] : {std::pair{level, no_table}, {no_counts, level}, {elsewhere, level}}) {
      const Status st = m3.Record(*s, out, in, *nbr);
      ASSERT_FALSE(st.ok());
      EXPECT_NE(st.error().find("kernel_map"), std::string::npos) << st.error();
    }
  }, /*other_schedules=*/false);
}

}  // namespace pomona::test
