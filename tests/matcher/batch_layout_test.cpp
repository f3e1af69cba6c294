// The batch layout's images (pipeline/matcher/batch_layout.h Sides): every batch image found
// once, wherever its clouds recur, laid out smallest first two to a pair, each batch image's
// row pointing at its own side's tokens.
#include "pipeline/matcher/batch_layout.h"

#include <map>
#include <random>

#include "tests/harness.h"

namespace pomona::test {
namespace {

TEST(BatchLayout, SidesFindEachImageOnce) {
  const uint64_t seed = FreshSeed();
  std::mt19937_64 rng(seed);
  // 9 images of 0-12 fruitlets (one empty), each a side of several pairs.
  std::vector<std::vector<Cloud>> images(9);
  for (size_t i = 0; i < images.size(); ++i) images[i].resize(i == 4 ? 0 : 1 + rng() % 12, Cloud{{0.f, 0.f, 0.f}});
  std::vector<std::vector<const Cloud*>> refs(images.size());
  for (size_t i = 0; i < images.size(); ++i)
    for (const Cloud& c : images[i]) refs[i].push_back(&c);
  std::vector<ClusterPairRef> pairs;
  std::vector<std::pair<size_t, size_t>> which;
  for (int k = 0; k < 40; ++k) {
    const size_t a = rng() % images.size(), b = rng() % images.size();
    pairs.push_back({refs[a], refs[b]});
    which.push_back({a, b});
  }
  Sides sides = PairSides(pairs);
  const Layout LS = PlanChunks(sides.pairs, 12, 4, 16);
  sides.Place(LS);
  ASSERT_EQ(sides.slot.size(), pairs.size() * 2);
  ASSERT_EQ(sides.row.size(), pairs.size() * 2);
  // The same image: the same slot and row; two images: two slots.
  std::map<size_t, uint32_t> slot_of;
  std::map<uint32_t, size_t> image_of;
  for (size_t p = 0; p < pairs.size(); ++p)
    for (int g = 0; g < 2; ++g) {
      const size_t image = g ? which[p].second : which[p].first;
      const uint32_t slot = sides.slot[p * 2 + g];
      auto [it, fresh] = slot_of.try_emplace(image, slot);
      EXPECT_EQ(it->second, slot) << "image " << image << ", seed " << seed;
      auto [jt, new_slot] = image_of.try_emplace(slot, image);
      EXPECT_EQ(jt->second, image) << "slot " << slot << ", seed " << seed;
      const ClusterPairRef& sp = sides.pairs[slot / 2];
      EXPECT_EQ(slot % 2 ? sp.b : sp.a, refs[image]) << "seed " << seed;
    }
  EXPECT_EQ(sides.pairs.size(), (slot_of.size() + 1) / 2);
  // Smallest first: the sides' sizes never fall along the slots.
  for (size_t i = 1; i < slot_of.size(); ++i) {
    const ClusterPairRef &x = sides.pairs[(i - 1) / 2], &y = sides.pairs[i / 2];
    EXPECT_LE(((i - 1) % 2 ? x.b : x.a).size(), (i % 2 ? y.b : y.a).size()) << "slot " << i << ", seed " << seed;
  }
  // Each batch image's row is its side's in the sides' layout.
  for (const Chunk& ch : LS.chunks)
    for (uint32_t q = 0; q < ch.pairs.size(); ++q)
      for (uint32_t g = 0; g < 2; ++g) {
        const uint32_t slot = ch.pairs[q] * 2 + g;
        for (size_t k = 0; k < sides.slot.size(); ++k)
          if (sides.slot[k] == slot) EXPECT_EQ(sides.row[k], ch.row0 + (q * 2 + g) * ch.tokens) << "seed " << seed;
      }
  // Token counts in the pairs' own layout.
  const Layout L = PlanChunks(pairs, 12, 4, 16);
  const auto counts = PairCounts(pairs, L);
  for (const Chunk& ch : L.chunks)
    for (uint32_t q = 0; q < ch.pairs.size(); ++q) {
      EXPECT_EQ(counts[ch.count0 + q * 2], pairs[ch.pairs[q]].a.size());
      EXPECT_EQ(counts[ch.count0 + q * 2 + 1], pairs[ch.pairs[q]].b.size());
    }
}

}  // namespace
}  // namespace pomona::test
