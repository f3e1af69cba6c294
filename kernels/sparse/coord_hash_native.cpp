// CoordHash on the native CPU backend: the same table layout, built and probed on the host.
#include "kernels/sparse/coord_hash.h"
#include "kernels/cpu/sparse_host.h"
#include "runtime/thread_pool.h"

namespace pomona {

void CoordHash::RecordInsertNative(Stream& s, const Buffer& coords, const Buffer& counts, uint32_t slot, Buffer& table,
                                   const Buffer& status, uint64_t max_rows) const {
  const Coord* c = HostPtr<const Coord>(coords);
  const uint32_t* C = HostPtr<const uint32_t>(counts);
  uint32_t* t = HostPtr<uint32_t>(table);
  uint32_t* st = HostPtr<uint32_t>(status);
  const uint64_t slots = table.bytes() / 4;
  s.Host([=] {
    const uint32_t mask = static_cast<uint32_t>(slots - 1);
    const uint64_t n = std::min<uint64_t>(C[slot], max_rows);
    std::fill(t, t + slots, kEmpty);
    for (uint64_t i = 0; i < n; ++i)  // in index order: the first of equal coordinates stays
      if (cpu::InsertOrFind(t, mask, c, c[i], uint32_t(i)) == kEmpty) st[0] |= 1u;
  }, "coord_hash");
}

void CoordHash::RecordLookupNative(Stream& s, const Buffer& coords, const Buffer& counts, uint32_t slot,
                                   const Buffer& table, const Buffer& queries, uint64_t nq, Buffer& out) const {
  const Coord* c = HostPtr<const Coord>(coords);
  const Coord* q = HostPtr<const Coord>(queries);
  const uint32_t* C = HostPtr<const uint32_t>(counts);
  const uint32_t* t = HostPtr<const uint32_t>(table);
  uint32_t* o = HostPtr<uint32_t>(out);
  const uint32_t mask = static_cast<uint32_t>(table.bytes() / 4 - 1);
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    const uint32_t n = C[slot];
    pool.ParallelFor(nq, 4096, [&](uint64_t i0, uint64_t i1) {
      for (uint64_t i = i0; i < i1; ++i) o[i] = cpu::Lookup(t, mask, c, n, q[i]);
    });
  }, "coord_lookup");
}

}  // namespace pomona
