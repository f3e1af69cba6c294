#include "kernels/sparse/row_grid.h"

#include "tests/harness.h"
#include "tests/kernels/sparse_test_util.h"

namespace pomona::test {

// RowGrid's entries are the host's own grid (GridFor) for the device's counts, clamped to the
// bound: empty counts give empty dispatches, and grids past 65535 groups split into rows.
TEST_F(DeviceTest, RowGridSizesDispatchesByTheDeviceCounts) {
  if (ctx->native()) GTEST_SKIP() << "indirect dispatches are Vulkan's";
  const std::vector<uint32_t> rows = {0, 1, 7, 64, 1000, 123457, 9000001};
  const RowShape shapes[] = {{1, 8, 16, 64}, {13, 4, 1, 64}, {27, 1, 1, 64}, {1, 1, 3, 128}};
  const uint64_t bound = 5000000;
  auto counts = Counts(ctx, rows);
  auto grid = RowGrid::Create(ctx, uint32_t(rows.size() * std::size(shapes))).value();
  auto s = Stream::Create(ctx).value();
  for (size_t k = 0; k < std::size(shapes); ++k)
    ASSERT_TRUE(grid.Record(*s, *counts, 0, bound, shapes[k], uint32_t(k * rows.size()), uint32_t(rows.size())).ok());
  ASSERT_TRUE(s->Run().ok());
  const auto got = ReadVec<uint32_t>(grid.args(), rows.size() * std::size(shapes) * 3);
  for (size_t k = 0; k < std::size(shapes); ++k)
    for (size_t i = 0; i < rows.size(); ++i) {
      const RowShape& sh = shapes[k];
      const uint64_t n = std::min<uint64_t>(rows[i], bound);
      const uint64_t threads = (n * sh.mul + sh.div - 1) / sh.div * sh.tiles;
      const Grid want = threads ? GridFor(threads, sh.per_group) : Grid{0, 0};
      const uint32_t* e = &got[(k * rows.size() + i) * 3];
      EXPECT_EQ(e[0], want.x) << "shape " << k << ", rows " << rows[i];
      EXPECT_EQ(e[1], want.y) << "shape " << k << ", rows " << rows[i];
      EXPECT_EQ(e[2], 1u);
    }
  // An entry past the grid's size is an error, not a write past its buffer.
  EXPECT_FALSE(grid.Record(*s, *counts, 0, bound, shapes[0], uint32_t(rows.size() * std::size(shapes)), 1).ok());
}

}  // namespace pomona::test
