// KernelMap on the native CPU backend: one table lookup per output row and offset, rows across
// the thread pool. A submanifold map (output coordinates = input coordinates, odd K) is
// symmetric: o's neighbour at offset d is j exactly when j's neighbour at -d is o, so one
// lookup serves both and half the offsets are searched (the encoder's 27-offset maps were a
// third of its native time).
#include <atomic>

#include "kernels/cpu/sparse_host.h"
#include "kernels/sparse/kernel_map.h"
#include "runtime/thread_pool.h"

namespace pomona {

void KernelMap::RecordNative(Stream& s, const Buffer& out_coords, const Buffer& counts, uint32_t out_slot,
                             uint64_t max_out, const Buffer& in_coords, uint32_t in_slot, const Buffer& in_table,
                             int32_t in_stride, Buffer& nbr) const {
  const Coord* oc = HostPtr<const Coord>(out_coords);
  const Coord* ic = HostPtr<const Coord>(in_coords);
  const uint32_t* C = HostPtr<const uint32_t>(counts);
  const uint32_t* table = HostPtr<const uint32_t>(in_table);
  uint32_t* N = HostPtr<uint32_t>(nbr);
  const uint32_t mask = static_cast<uint32_t>(in_table.bytes() / 4 - 1), K = K_, KV = volume();
  const bool self = &out_coords == &in_coords && out_slot == in_slot && K % 2 == 1;
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    const uint64_t n = std::min<uint64_t>(C[out_slot], max_out);
    const uint32_t nin = C[in_slot];
    std::vector<std::array<int32_t, 3>> off(KV);
    for (uint32_t k = 0; k < KV; ++k) off[k] = KernelOffset(k, K);
    auto at = [&](uint64_t o, uint32_t k) {
      return Coord{oc[o].b, oc[o].x + off[k][0] * in_stride, oc[o].y + off[k][1] * in_stride,
                   oc[o].z + off[k][2] * in_stride};
    };
    if (self && n == nin) {
      // Symmetry needs distinct coordinates: every row must find itself at the centre.
      std::atomic<bool> distinct{true};
      pool.ParallelFor(n, 1024, [&](uint64_t o0, uint64_t o1) {
        for (uint64_t o = o0; o < o1; ++o)
          if (cpu::Lookup(table, mask, ic, nin, oc[o]) != o) distinct.store(false, std::memory_order_relaxed);
      });
      if (distinct.load()) {
        const uint32_t centre = KV / 2;
        pool.ParallelFor(n, 1024, [&](uint64_t o0, uint64_t o1) { std::fill(N + o0 * KV, N + o1 * KV, kEmpty); });
        pool.ParallelFor(n, 256, [&](uint64_t o0, uint64_t o1) {
          for (uint64_t o = o0; o < o1; ++o) {
            N[o * KV + centre] = uint32_t(o);
            for (uint32_t k = 0; k < centre; ++k) {
              const uint32_t j = cpu::Lookup(table, mask, ic, nin, at(o, k));
              if (j == kEmpty) continue;
              N[o * KV + k] = j;  // rows' lower offsets are written by their own task only,
              N[uint64_t{j} * KV + (KV - 1 - k)] = uint32_t(o);  // upper ones by the neighbour's
            }
          }
        });
        return;
      }
    }
    pool.ParallelFor(n, 256, [&](uint64_t o0, uint64_t o1) {
      for (uint64_t o = o0; o < o1; ++o)
        for (uint32_t k = 0; k < KV; ++k) N[o * KV + k] = cpu::Lookup(table, mask, ic, nin, at(o, k));
    });
  }, "kernel_map");
}

}  // namespace pomona
