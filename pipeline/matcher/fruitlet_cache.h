// FruitletCache: what the matcher computes per fruitlet cloud rather than per pair (the box
// corners on the host, the shape descriptor on the device), kept across Matcher::Run calls so
// that `batch` and `eval` encode each capture's fruitlets once per run, however many pairs and
// submissions they appear in. Keyed by the cloud's content (two independent 64-bit hashes and
// the point count: a false hit needs a 128-bit collision).
#pragma once
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "pipeline/matcher/matcher_config.h"

namespace pomona {

class FruitletCache {
 public:
  struct Entry {
    std::vector<float> corners;     // positional descriptor input (empty until computed)
    std::vector<float> descriptor;  // shape descriptor (empty until encoded)
  };
  explicit FruitletCache(size_t capacity = size_t{1} << 16) : capacity_(capacity) {}
  // Entries stay valid until the next MakeRoom.
  Entry& Get(const Cloud& c);
  // Drops everything when adding `n` entries could pass the capacity (a season's fruitlets fit).
  void MakeRoom(size_t n) {
    if (map_.size() + n > capacity_) map_.clear();
  }
  size_t size() const { return map_.size(); }
  void Clear() { map_.clear(); }

 private:
  struct Key {
    uint64_t h1, h2, n;
    bool operator==(const Key& o) const { return h1 == o.h1 && h2 == o.h2 && n == o.n; }
  };
  struct KeyHash {
    size_t operator()(const Key& k) const { return size_t(k.h1); }
  };
  static Key KeyOf(const Cloud& c);
  size_t capacity_;
  std::unordered_map<Key, Entry, KeyHash> map_;
};

}  // namespace pomona
