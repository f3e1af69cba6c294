#include "pipeline/matcher/fruitlet_cache.h"

#include <cstring>

namespace pomona {

FruitletCache::Key FruitletCache::KeyOf(const Cloud& c) {
  // FNV-1a over the bytes, and a multiply-xorshift over 64-bit words of them.
  const auto* b = reinterpret_cast<const unsigned char*>(c.data());
  const size_t bytes = c.size() * sizeof(c[0]);
  uint64_t h1 = 1469598103934665603ull, h2 = 0x9E3779B97F4A7C15ull ^ bytes;
  for (size_t i = 0; i < bytes; ++i) h1 = (h1 ^ b[i]) * 1099511628211ull;
  for (size_t i = 0; i < bytes; i += 8) {
    uint64_t w = 0;
    std::memcpy(&w, b + i, std::min<size_t>(8, bytes - i));
    h2 = (h2 ^ w) * 0xBF58476D1CE4E5B9ull;
    h2 ^= h2 >> 31;
  }
  return {h1, h2, c.size()};
}

FruitletCache::Entry& FruitletCache::Get(const Cloud& c) { return map_[KeyOf(c)]; }

}  // namespace pomona
