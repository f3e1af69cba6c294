// The native sparse convolutions' neighbour lists (kernels/cpu/present_neighbours.h), the
// AVX-512 path and the portable one, against a plain loop on fresh random kernel maps with about
// half the entries absent, outputs poisoned, over row ranges that are not whole registers.
#include "kernels/cpu/present_neighbours.h"

#include <random>

#include "kernels/sparse/coord_hash.h"
#include "tests/harness.h"

namespace pomona::test {
namespace {

constexpr uint32_t kPoison = 0xDEADBEEFu;

std::vector<uint32_t> RandomMap(uint64_t rows, uint32_t kv, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<uint32_t> row(0, 999999);
  std::vector<uint32_t> nbr(rows * kv);
  for (auto& v : nbr) v = rng() % 2 ? row(rng) : kEmpty;
  return nbr;
}

TEST(PresentNeighbours, MatchesThePlainLoop) {
  const uint64_t seed = FreshSeed();
  for (const uint32_t kv : {8u, 27u}) {
    const uint64_t rows = 300;
    const auto nbr = RandomMap(rows, kv, seed + kv);
    const std::pair<uint64_t, uint64_t> ranges[] = {{0, 1}, {0, 16}, {3, 20}, {17, 145}, {100, 300}, {299, 300}};
    for (const auto& [o0, o1] : ranges)
      for (uint32_t k = 0; k < kv; ++k) {
        std::vector<uint32_t> want_src, want_dst;
        for (uint64_t o = o0; o < o1; ++o)
          if (nbr[o * kv + k] != kEmpty) want_src.push_back(nbr[o * kv + k]), want_dst.push_back(uint32_t(o - o0));
        for (const bool portable : {false, true}) {
          std::vector<uint32_t> src(o1 - o0 + 16, kPoison), dst(o1 - o0 + 16, kPoison);
          const uint32_t m = portable ? cpu::PresentNeighboursPortable(nbr.data(), kv, k, o0, o1, src.data(), dst.data())
                                      : cpu::PresentNeighbours(nbr.data(), kv, k, o0, o1, src.data(), dst.data());
          ASSERT_EQ(m, want_src.size()) << "kv " << kv << " k " << k << " rows " << o0 << ".." << o1 << ", seed " << seed;
          src.resize(m);
          dst.resize(m);
          EXPECT_EQ(src, want_src) << "kv " << kv << " k " << k << (portable ? " portable" : "") << ", seed " << seed;
          EXPECT_EQ(dst, want_dst) << "kv " << kv << " k " << k << (portable ? " portable" : "") << ", seed " << seed;
        }
      }
  }
}

TEST(PresentNeighbours, RowsReferencedIsOnePastTheLargestRow) {
  const uint64_t seed = FreshSeed();
  for (const uint64_t count : {0ull, 1ull, 15ull, 16ull, 17ull, 1000ull}) {
    auto nbr = RandomMap(count, 1, seed + count);
    uint32_t want = 0;
    for (uint32_t v : nbr)
      if (v != kEmpty) want = std::max(want, v + 1);
    EXPECT_EQ(cpu::RowsReferenced(nbr.data(), count), want) << count << " entries, seed " << seed;
  }
  const std::vector<uint32_t> none(40, kEmpty);
  EXPECT_EQ(cpu::RowsReferenced(none.data(), none.size()), 0u);
}

}  // namespace
}  // namespace pomona::test
