// The fp32 register tiles (kernels/cpu/fp32_gemm.h) on the CPUs that have AVX-512: gathered rows
// times packed weights, added to their (distinct, shuffled) output rows, against the product
// summed in double. Shapes cover every row remainder of each tile width (1-16 rows), column
// counts that are not whole 16-column blocks or 64-column groups, and depths from 1.
#include <algorithm>
#include <numeric>
#include <random>

#include "kernels/cpu/fp32_gemm.h"
#include "tests/harness.h"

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
    const uint32_t out_rows = s.m + 11;  // rows no product lands on must stay as they were
    const std::vector<float> x = Random(size_t{s.m} * s.k, seed), w = Random(size_t{s.k} * s.n, seed + 1);
    const std::vector<float> c0 = Random(size_t{out_rows} * s.n, seed + 2);
    std::vector<uint32_t> dst(out_rows);
    std::iota(dst.begin(), dst.end(), 0u);
    std::shuffle(dst.begin(), dst.end(), std::mt19937_64(seed + 3));
    dst.resize(s.m);
    std::vector<const float*> rows(s.m);
    for (uint32_t i = 0; i < s.m; ++i) rows[i] = x.data() + size_t{(i * 7) % s.m} * s.k;  // gathered out of order
    std::vector<float> ref = c0;
    for (uint32_t i = 0; i < s.m; ++i)
      for (uint32_t j = 0; j < s.n; ++j) {
        double sum = 0;
        for (uint32_t t = 0; t < s.k; ++t) sum += double(x[size_t{(i * 7) % s.m} * s.k + t]) * double(w[size_t{t} * s.n + j]);
        ref[size_t{dst[i]} * s.n + j] += float(sum);
      }
    std::vector<float> c = c0;
    GemmFp32ScatterAdd(rows.data(), dst.data(), s.m, Fp32Weights::Pack(w.data(), s.k, s.n), c.data(), s.n);
    // fp32 sums of k products against double ones: ~sqrt(k) * 2^-24 relative, under 1e-6.
    EXPECT_TRUE(WithinRel(c, ref, 1e-6)) << s.m << "x" << s.k << "x" << s.n << ", seed " << seed;
  }
}

}  // namespace
}  // namespace pomona::test
