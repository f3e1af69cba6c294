#include "kernels/sparse/coord_hash.h"

#include "tests/harness.h"
#include "tests/kernels/sparse_test_util.h"

namespace pomona::test {

TEST_F(DeviceTest, CoordHashInsertLookupMatchesReference) {
  ForEachBackend([&] {
    const uint64_t seed = FreshSeed();
    // Coordinates with duplicates: the table keeps the smallest index of each.
    auto uniq = RandomCoords(3000, 7, 40, 1, seed);
    std::mt19937_64 rng(seed + 1);
    std::vector<Coord> coords = uniq;
    for (int i = 0; i < 1000; ++i) coords.push_back(uniq[rng() % uniq.size()]);
    std::vector<Coord> queries(coords.begin(), coords.begin() + 2000);
    auto absent = RandomCoords(2000, 9, 60, 1, seed + 2);
    queries.insert(queries.end(), absent.begin(), absent.end());
    auto ref = CoordHash::ReferenceLookup(coords, queries);

    auto hash = CoordHash::Create(ctx).value();
    auto dcoords = UploadVec(ctx, coords), dq = UploadVec(ctx, queries);
    auto counts = Counts(ctx, {0, uint32_t(coords.size())});
    auto table = Buffer::Create(ctx, HashCapacity(coords.size()) * 4).value();
    auto out = Buffer::Create(ctx, queries.size() * 4).value();
    out->Fill(0x12345678).value();
    auto status = CoordHash::CreateStatus(ctx).value();
    auto s = Stream::Create(ctx).value();
    hash.RecordInsert(*s, *dcoords, *counts, 1, *table, *status, coords.size()).value();
    hash.RecordLookup(*s, *dcoords, *counts, 1, *table, *dq, queries.size(), *out, *status).value();
    ASSERT_TRUE(s->Run().ok());
    ASSERT_TRUE(CoordHash::CheckStatus(*status).ok());
    EXPECT_EQ(ReadVec<uint32_t>(*out, queries.size()), ref) << "seed " << seed;
  });
}

TEST_F(DeviceTest, CoordHashReportsOverflow) {
  // 64 slots cannot hold 200 distinct keys: the bounded probing must say so, not loop.
  auto coords = RandomCoords(200, 1, 50, 1, FreshSeed());
  auto hash = CoordHash::Create(ctx).value();
  auto dcoords = UploadVec(ctx, coords);
  auto counts = Counts(ctx, {uint32_t(coords.size())});
  auto table = Buffer::Create(ctx, 64 * 4).value();
  auto status = CoordHash::CreateStatus(ctx).value();
  auto s = Stream::Create(ctx).value();
  hash.RecordInsert(*s, *dcoords, *counts, 0, *table, *status, coords.size()).value();
  ASSERT_TRUE(s->Run().ok());
  auto st = CoordHash::CheckStatus(*status);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find("overflow"), std::string::npos);
}

}  // namespace pomona::test
