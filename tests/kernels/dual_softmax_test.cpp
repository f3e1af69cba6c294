#include "kernels/match/dual_softmax.h"

#include <algorithm>

#include "tests/harness.h"
#include "tests/kernels/sparse_test_util.h"

namespace pomona::test {

// The model's T = 12 and, laid out with fewer rows per image (a batch of small clusters), N = 5.
TEST_F(DeviceTest, DualSoftmaxMatchesReference) {
  ForEachBackend([&] {
   for (const uint32_t N : {12u, 5u}) {
    const uint32_t D = 256, T = N, P = 101;
    const float threshold = 0.1f;
    const uint64_t seed = FreshSeed();
    std::mt19937_64 rng(seed);
    std::vector<uint32_t> counts(P * 2);
    for (auto& c : counts) c = rng() % (T + 1);
    counts[0] = 0;
    counts[2] = counts[3] = T;
    // Image B is a noisy permutation of image A so that there are real matches to find.
    auto f = Random(uint64_t{P} * 2 * T * (D + 1), seed + 1, -1.f, 1.f);
    for (uint32_t p = 0; p < P; ++p)
      for (uint32_t j = 0; j < T; ++j) {
        const uint32_t i = (j * 5 + p) % T;
        for (uint32_t c = 0; c < D; ++c)
          f[(uint64_t(p * 2 + 1) * T + j) * (D + 1) + c] += 2.f * f[(uint64_t(p * 2) * T + i) * (D + 1) + c];
      }
    std::vector<float> rP, rs;
    std::vector<int32_t> rm;
    DualSoftmax::Reference(f, counts, P, D, T, threshold, rP, rm, rs);
    auto op = DualSoftmax::Create(ctx, D, 12).value();
    auto df = Upload(ctx, f);
    auto dc = UploadVec(ctx, counts);
    auto dP = PoisonedBuffer(ctx, rP.size()), dm = PoisonedBuffer(ctx, rm.size()), ds = PoisonedBuffer(ctx, rs.size());
    auto s = Stream::Create(ctx).value();
    op.Record(*s, *df, *dc, *dP, *dm, *ds, P, threshold, N).value();
    ASSERT_TRUE(s->Run().ok());
    EXPECT_TRUE(WithinRel(Download(*dP, rP.size()), rP, 1e-5)) << "seed " << seed << ", N " << N;
    // Matches are argmaxes: a GPU may round a near-tie (or a score next to the threshold) the
    // other way. Pairs whose reference holds such a near-tie (log-space gap < 1e-4) are left out
    // of the exact comparison; random data has few of them.
    const auto dev_m = ReadVec<int32_t>(*dm, rm.size());
    const auto dev_s = Download(*ds, rs.size());
    const uint32_t T1 = T + 1;
    int ambiguous = 0;
    std::vector<float> ref_s, got_s;
    for (uint32_t p = 0; p < P; ++p) {
      const uint32_t na = std::min(counts[p * 2], T), nb = std::min(counts[p * 2 + 1], T);
      const float* L = &rP[uint64_t(p) * T1 * T1];
      bool near_tie = false;
      auto check = [&](float best, float second) { near_tie |= best - second < 1e-4f; };
      for (uint32_t i = 0; i < na && nb > 0; ++i) {
        std::vector<float> row(L + i * T1, L + i * T1 + nb);
        std::sort(row.rbegin(), row.rend());
        if (row.size() > 1) check(row[0], row[1]);
        near_tie |= std::abs(row[0] - std::log(threshold)) < 1e-4f;
      }
      for (uint32_t j = 0; j < nb && na > 0; ++j) {
        std::vector<float> col;
        for (uint32_t i = 0; i < na; ++i) col.push_back(L[i * T1 + j]);
        std::sort(col.rbegin(), col.rend());
        if (col.size() > 1) check(col[0], col[1]);
      }
      if (near_tie) {
        ++ambiguous;
        continue;
      }
      for (uint32_t k = 0; k < 2 * T; ++k)
        EXPECT_EQ(dev_m[uint64_t(p) * 2 * T + k], rm[uint64_t(p) * 2 * T + k]) << "pair " << p << " seed " << seed;
      for (uint32_t k = 0; k < T; ++k) ref_s.push_back(rs[uint64_t(p) * T + k]), got_s.push_back(dev_s[uint64_t(p) * T + k]);
    }
    EXPECT_LT(ambiguous, int(P) / 10) << "seed " << seed;
    EXPECT_TRUE(WithinRel(got_s, ref_s, 1e-5)) << "seed " << seed;
    int matched = 0;
    for (auto m : rm) matched += m >= 0;
    EXPECT_GT(matched, int(P * N / 12));  // the data does have matches
   }
  });
}

}  // namespace pomona::test
