#include "kernels/sparse/unique_coords.h"

namespace pomona {

Result<UniqueCoords> UniqueCoords::Create(std::shared_ptr<Context> ctx, uint64_t capacity) {
  UniqueCoords u;
  const uint64_t n = u.capacity_ = std::max<uint64_t>(capacity, 1);
  POMONA_ASSIGN(auto c, Compact::Create(ctx, 0));
  u.compact_ = std::make_shared<Compact>(std::move(c));
  POMONA_ASSIGN(auto h, CoordHash::Create(ctx));
  u.hash_ = std::make_shared<CoordHash>(std::move(h));
  POMONA_ASSIGN(u.table_, Buffer::Create(ctx, HashCapacity(n) * 4));
  POMONA_ASSIGN(u.keys_, Buffer::Create(ctx, n * 16));
  POMONA_ASSIGN(u.flags_, Buffer::Create(ctx, n * 4));
  POMONA_ASSIGN(u.ranks_, Buffer::Create(ctx, n * 4));
  POMONA_ASSIGN(u.blocks_, Buffer::Create(ctx, u.compact_->BlockCount(n) * 4));
  return u;
}

Status UniqueCoords::RecordClear(Stream& s) const { s.Fill(*table_, kEmpty);
  return {};
}

Status UniqueCoords::RecordCompact(Stream& s, Buffer& counts, uint32_t in_slot, uint32_t n, uint32_t out_slot,
                                 Buffer& out_coords, Buffer& out_table, const Buffer& status) const {
  // A known count sizes the dispatches by itself; a device-side count needs the upper bound.
  const uint64_t rows = in_slot == kEmpty ? n : capacity_;
  CompactArgs a;
  a.flags = flags_.get();
  a.counts = &counts;
  a.in_slot = in_slot;
  a.n = n;
  a.out_slot = out_slot;
  a.capacity = rows;
  a.src_coords = keys_.get();
  a.dst_coords = &out_coords;
  a.ranks = ranks_.get();
  a.blocks = blocks_.get();
  POMONA_TRY(compact_->Record(s, a));
  POMONA_TRY(hash_->RecordInsert(s, out_coords, counts, out_slot, out_table, status, rows));
  return {};
}

}  // namespace pomona
