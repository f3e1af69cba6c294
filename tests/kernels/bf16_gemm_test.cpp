// The bf16 GEMM's instruction-set paths (kernels/cpu/bf16_gemm.h), each on the CPUs that have it:
// gathered rows times packed weights, added to their (distinct, shuffled) output rows, against
// the plain product on bf16-rounded inputs summed in double. Shapes cover every row remainder of
// the AVX-512 register tiles (1-16 rows per tile), column counts that are not whole 16-column
// blocks and depths that are not whole 32-deep blocks.
#include "kernels/cpu/bf16_gemm.h"

#include <cstring>

#include "tests/harness.h"
#include "tests/kernels/scatter_add_case.h"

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
    const ScatterAddCase c = ScatterAddCase::Make(s.m, s.k, s.n, seed, /*bf16_rounded=*/true);
    std::vector<float> out = c.c0;
    GemmBf16ScatterAdd(isa, c.rows.data(), c.dst.data(), s.m, Bf16Weights::Pack(c.w.data(), s.k, s.n), out.data(), s.n);
    EXPECT_TRUE(WithinRel(out, c.ref, 1e-6)) << s.m << "x" << s.k << "x" << s.n << ", seed " << seed;
  }
}

// Rows rounded once (ToBf16Rows, into a poisoned buffer: a pad left as NaN would show) and read in
// place: the same sums as from fp32 rows.
TEST_P(Bf16GemmTest, RowsScatterAddMatchesReferenceOnRoundedInputs) {
  const Bf16Isa isa = GetParam();
  if (!Bf16IsaAvailable(isa)) POMONA_SKIP_LACKING(std::string(ToString(isa)) + " (this CPU)");
  const Shape shapes[] = {{1, 32, 16}, {17, 40, 48}, {47, 128, 256}, {13, 96, 40}, {7, 33, 200}, {100, 64, 32}};
  for (const Shape& s : shapes) {
    const uint64_t seed = FreshSeed();
    const ScatterAddCase c = ScatterAddCase::Make(s.m, s.k, s.n, seed, /*bf16_rounded=*/true);
    const uint32_t kp = Bf16RowLength(s.k);
    std::vector<uint16_t> xb(size_t{s.m} * kp, 0x7fc0);  // bf16 NaN
    ToBf16Rows(c.x.data(), s.m, s.k, xb.data());
    const std::vector<float> rounded = RoundToBf16(c.x);
    for (uint32_t i = 0; i < s.m; ++i)
      for (uint32_t j = 0; j < kp; ++j) {
        uint32_t bits = 0;
        if (j < s.k) std::memcpy(&bits, &rounded[size_t{i} * s.k + j], 4);
        ASSERT_EQ(xb[size_t{i} * kp + j], uint16_t(bits >> 16)) << "row " << i << " column " << j << ", seed " << seed;
      }
    std::vector<const uint16_t*> rows(s.m);
    for (uint32_t i = 0; i < s.m; ++i) rows[i] = xb.data() + size_t((c.rows[i] - c.x.data()) / s.k) * kp;
    std::vector<float> out = c.c0;
    GemmBf16RowsScatterAdd(isa, rows.data(), c.dst.data(), s.m, Bf16Weights::Pack(c.w.data(), s.k, s.n), out.data(), s.n);
    EXPECT_TRUE(WithinRel(out, c.ref, 1e-6)) << s.m << "x" << s.k << "x" << s.n << ", seed " << seed;
  }
}

INSTANTIATE_TEST_SUITE_P(Isa, Bf16GemmTest, ::testing::Values(Bf16Isa::kAvx512, Bf16Isa::kAmx),
                         [](const ::testing::TestParamInfo<Bf16Isa>& i) { return std::string(ToString(i.param)); });

}  // namespace
}  // namespace pomona::test
