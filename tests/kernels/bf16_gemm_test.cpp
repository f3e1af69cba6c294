// The bf16 GEMM's instruction-set paths (kernels/cpu/bf16_gemm.h), each on the CPUs that have it:
// gathered rows times packed weights, added to their (distinct, shuffled) output rows, against
// the plain product on bf16-rounded inputs summed in double. Shapes cover every row remainder of
// the AVX-512 register tiles (1-16 rows per tile), column counts that are not whole 16-column
// blocks and depths that are not whole 32-deep blocks.
#include <algorithm>
#include <numeric>
#include <random>

#include "kernels/cpu/bf16_gemm.h"
#include "tests/harness.h"

namespace pomona::test {
namespace {

struct Shape {
  uint32_t m, k, n;
};

class Bf16GemmTest : public ::testing::TestWithParam<Bf16Isa> {};

TEST_P(Bf16GemmTest, ScatterAddMatchesReferenceOnRoundedInputs) {
  const Bf16Isa isa = GetParam();
  if (!Bf16IsaAvailable(isa)) POMONA_SKIP_LACKING(std::string(ToString(isa)) + " (this CPU)");
  const Shape shapes[] = {{1, 32, 16},   {5, 32, 32},   {17, 40, 48},  {33, 64, 64},  {47, 128, 256},
                          {38, 256, 256}, {13, 96, 40}, {64, 256, 80}, {7, 33, 200}, {100, 64, 32}};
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

    const std::vector<float> xr = RoundToBf16(x), wr = RoundToBf16(w);
    std::vector<float> ref = c0;
    for (uint32_t i = 0; i < s.m; ++i)
      for (uint32_t j = 0; j < s.n; ++j) {
        double sum = 0;
        for (uint32_t t = 0; t < s.k; ++t)
          sum += double(xr[size_t{(i * 7) % s.m} * s.k + t]) * double(wr[size_t{t} * s.n + j]);
        ref[size_t{dst[i]} * s.n + j] += float(sum);
      }
    std::vector<float> c = c0;
    GemmBf16ScatterAdd(isa, rows.data(), dst.data(), s.m, Bf16Weights::Pack(w.data(), s.k, s.n), c.data(), s.n);
    EXPECT_TRUE(WithinRel(c, ref, 1e-6)) << s.m << "x" << s.k << "x" << s.n << ", seed " << seed;
  }
}

INSTANTIATE_TEST_SUITE_P(Isa, Bf16GemmTest, ::testing::Values(Bf16Isa::kAvx512, Bf16Isa::kAmx),
                         [](const ::testing::TestParamInfo<Bf16Isa>& i) { return std::string(ToString(i.param)); });

}  // namespace
}  // namespace pomona::test
