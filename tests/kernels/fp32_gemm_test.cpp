// The fp32 register tiles (kernels/cpu/fp32_gemm.h) on the CPUs that have AVX-512: gathered rows
// times packed weights, added to their (distinct, shuffled) output rows, against the product
// summed in double. Shapes cover every row remainder of each tile width (1-16 rows), column
// counts that are not whole 16-column blocks or 64-column groups, and depths from 1.
#include "kernels/cpu/fp32_gemm.h"
#include "tests/harness.h"
#include "tests/kernels/scatter_add_case.h"

namespace pomona::test {
namespace {

struct Shape {
  uint32_t m, k, n;
};

TEST(Fp32Tiles, ScatterAddMatchesReference) {
  if (!Fp32TilesAvailable()) POMONA_SKIP_LACKING("AVX-512 (this CPU)");
  const Shape shapes[] = {{1, 1, 16},    {5, 3, 32},    {17, 40, 48},  {33, 16, 64},   {47, 128, 256}, {38, 256, 768},
                          {13, 96, 40},  {64, 256, 80}, {7, 33, 200},  {100, 1, 17},   {11, 17, 1},    {64, 256, 256}};
  for (const Shape& s : shapes) {
    const uint64_t seed = FreshSeed();
    const ScatterAddCase c = ScatterAddCase::Make(s.m, s.k, s.n, seed, /*bf16_rounded=*/false);
    std::vector<float> out = c.c0;
    GemmFp32ScatterAdd(c.rows.data(), c.dst.data(), s.m, Fp32Weights::Pack(c.w.data(), s.k, s.n), out.data(), s.n);
    // fp32 sums of k products against double ones: ~sqrt(k) * 2^-24 relative, under 1e-6.
    EXPECT_TRUE(WithinRel(out, c.ref, 1e-6)) << s.m << "x" << s.k << "x" << s.n << ", seed " << seed;
  }
}

}  // namespace
}  // namespace pomona::test
