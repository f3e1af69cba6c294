#include "pipeline/matcher/fruitlet_cache.h"

#include <cstring>

namespace pomona {

FruitletCache::Key FruitletCache::KeyOf(const Cloud& c) {
  // Two multiply-xorshift chains of different constants over the 64-bit words of the bytes
  // (the tail word zero-padded, the length folded into both seeds): 8 bytes a step, the two
  // chains independent, so hashing a fruitlet's cloud costs about a microsecond.
  const auto* b = reinterpret_cast<const unsigned char*>(c.data());
  const size_t bytes = c.size() * sizeof(c[0]);
  uint64_t h1 = 0xCBF29CE484222325ull ^ bytes, h2 = 0x9E3779B97F4A7C15ull ^ (bytes * 0x94D049BB133111EBull);
  for (size_t i = 0; i < bytes; i += 8) {
    uint64_t w = 0;
    std::memcpy(&w, b + i, std::min<size_t>(8, bytes - i));
    h1 = (h1 ^ w) * 0xFF51AFD7ED558CCDull;
    h1 ^= h1 >> 29;
    h2 = (h2 ^ w) * 0xBF58476D1CE4E5B9ull;
    h2 ^= h2 >> 31;
  }
  return {h1, h2, c.size()};
}

FruitletCache::Entry& FruitletCache::Get(const Cloud& c) { return map_[KeyOf(c)]; }

}  // namespace pomona
