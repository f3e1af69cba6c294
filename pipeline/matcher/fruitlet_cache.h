// FruitletCache: what the matcher computes per fruitlet cloud rather than per pair (the box
// corners on the host, the shape descriptor on the device), kept across Matcher::Run calls so
// that `batch` and `eval` encode each capture's fruitlets once per run, however many pairs and
// submissions they appear in. Keyed by the cloud's content (two independent 64-bit hashes and
// the point count: a false hit needs a 128-bit collision). The descriptors themselves stay on
// the device, in the matcher's descriptor tensor: an entry holds its row there.
#pragma once
#include <algorithm>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "pomona/matcher_config.h"

namespace pomona {

class FruitletCache {
 public:
  struct Entry {
    std::vector<float> corners;  // positional descriptor input (empty until computed)
    int64_t row = -1;            // the shape descriptor's row on the device (-1 until encoded)
  };
  static constexpr size_t kDefaultCapacity = size_t{1} << 16;
  explicit FruitletCache(size_t capacity = kDefaultCapacity) : capacity_(std::max<size_t>(capacity, 1)) {}
  size_t capacity() const { return capacity_; }
  // Entries stay valid until the next MakeRoom.
  Entry& Get(const Cloud& c);
  // Drops everything when adding `n` entries could pass the capacity (a season's fruitlets fit).
  void MakeRoom(size_t n) {
    if (map_.size() + n > capacity_) Clear();
  }
  // A new descriptor row for `e` (rows are handed out in order; fewer than capacity()).
  void GiveRow(Entry& e) { e.row = int64_t(rows_++); }
  size_t rows() const { return rows_; }
  size_t size() const { return map_.size(); }
  void Clear() {
    map_.clear();
    rows_ = 0;
  }

 private:
  struct Key {
    uint64_t h1, h2, n;
    bool operator==(const Key& o) const { return h1 == o.h1 && h2 == o.h2 && n == o.n; }
  };
  struct KeyHash {
    size_t operator()(const Key& k) const { return size_t(k.h1); }
  };
  static Key KeyOf(const Cloud& c);
  size_t capacity_, rows_ = 0;
  std::unordered_map<Key, Entry, KeyHash> map_;
};

}  // namespace pomona
