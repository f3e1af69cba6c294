// KernelMap on the native CPU backend: one table lookup per output row and offset, rows across
// the thread pool.
#include "kernels/cpu/sparse_host.h"
#include "kernels/kernel_map.h"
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
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    const uint64_t n = std::min<uint64_t>(C[out_slot], max_out);
    const uint32_t nin = C[in_slot];
    std::vector<std::array<int32_t, 3>> off(KV);
    for (uint32_t k = 0; k < KV; ++k) off[k] = KernelOffset(k, K);
    pool.ParallelFor(n, 256, [&](uint64_t o0, uint64_t o1) {
      for (uint64_t o = o0; o < o1; ++o)
        for (uint32_t k = 0; k < KV; ++k) {
          const Coord q{oc[o].b, oc[o].x + off[k][0] * in_stride, oc[o].y + off[k][1] * in_stride,
                        oc[o].z + off[k][2] * in_stride};
          N[o * KV + k] = cpu::Lookup(table, mask, ic, nin, q);
        }
    });
  }, "kernel_map");
}

}  // namespace pomona
