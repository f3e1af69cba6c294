// KernelMap on the native CPU backend. Each batch element's input voxels go into a table of its
// own (packed local coordinates and row, at most an eighth full: a fruitlet's few hundred voxels
// take a few KiB, which stay in L1), and each output row of the element looks its K^3 neighbours
// up there, instead of probing the whole batch's table and coordinates (megabytes, a cache miss
// a probe; those lookups were ~40 % of the encoder's native time). Batch elements run across
// the thread pool. An element wider than the packed key (or off its stride's lattice) takes the
// batch's table instead; both keep the smallest row among equal coordinates.
#include <algorithm>
#include <array>
#include <vector>

#include "kernels/cpu/sparse_host.h"
#include "kernels/sparse/kernel_map.h"
#include "runtime/thread_pool.h"

namespace pomona {
namespace {

// A batch element's voxels in cells of the input stride from its box's corner, 10 bits an axis
// packed into one key; a wider element takes the batch's table.
constexpr int64_t kAxisCells = 1024;
constexpr uint64_t kFree = ~uint64_t{0};  // no key has its top bits set
// Boxes up to 2^21 cells (256 KiB of bitmap) take the dense index.
constexpr uint64_t kDenseCells = uint64_t{1} << 21;

// The rows of each batch element b (0 <= b < count.size()), bucketed in ascending order.
struct Buckets {
  std::vector<uint32_t> start, rows;  // rows[start[b] .. start[b + 1])
  Buckets(const Coord* c, uint64_t n, uint32_t batches) : start(batches + 1, 0), rows(n) {
    for (uint64_t i = 0; i < n; ++i)
      if (c[i].b >= 0 && uint32_t(c[i].b) < batches) ++start[c[i].b + 1];
    for (uint32_t b = 0; b < batches; ++b) start[b + 1] += start[b];
    std::vector<uint32_t> at(start.begin(), start.end() - 1);
    rows.resize(start[batches]);
    for (uint64_t i = 0; i < n; ++i)
      if (c[i].b >= 0 && uint32_t(c[i].b) < batches) rows[at[c[i].b]++] = uint32_t(i);
  }
};

}  // namespace

void KernelMap::RecordNative(Stream& s, const Buffer& out_coords, const Buffer& counts, uint32_t out_slot,
                             uint64_t max_out, const Buffer& in_coords, uint32_t in_slot, const Buffer& in_table,
                             int32_t in_stride, Buffer& nbr) const {
  const Coord* oc = HostPtr<const Coord>(out_coords);
  const Coord* ic = HostPtr<const Coord>(in_coords);
  const uint32_t* C = HostPtr<const uint32_t>(counts);
  const uint32_t* table = HostPtr<const uint32_t>(in_table);
  uint32_t* N = HostPtr<uint32_t>(nbr);
  const uint32_t mask = static_cast<uint32_t>(in_table.bytes() / 4 - 1), K = K_, KV = volume();
  // Output rows are input rows (a submanifold map, odd K).
  const bool self = &out_coords == &in_coords && out_slot == in_slot && K % 2 == 1;
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    const uint64_t n = std::min<uint64_t>(C[out_slot], max_out);
    const uint32_t nin = C[in_slot];
    std::vector<std::array<int32_t, 3>> off(KV);
    for (uint32_t k = 0; k < KV; ++k) off[k] = KernelOffset(k, K);
    auto hashed = [&](uint64_t o) {
      for (uint32_t k = 0; k < KV; ++k)
        N[o * KV + k] = cpu::Lookup(table, mask, ic, nin, {oc[o].b, oc[o].x + off[k][0] * in_stride,
                                                          oc[o].y + off[k][1] * in_stride, oc[o].z + off[k][2] * in_stride});
    };
    int32_t max_b = -1;
    bool bucketable = in_stride > 0;
    for (uint32_t i = 0; i < nin && bucketable; ++i) {
      bucketable = ic[i].b >= 0 && uint64_t(ic[i].b) < uint64_t{nin} + 1;
      max_b = std::max(max_b, ic[i].b);
    }
    if (!bucketable) {  // batch ids a bucket cannot hold: the table for every row
      pool.ParallelFor(n, 256, [&](uint64_t o0, uint64_t o1) {
        for (uint64_t o = o0; o < o1; ++o) hashed(o);
      });
      return;
    }
    const uint32_t batches = uint32_t(max_b + 1);
    const Buckets in(ic, nin, batches), out(oc, n, batches);
    // Output rows of a batch id no input has find nothing.
    pool.ParallelFor(n, 1024, [&](uint64_t o0, uint64_t o1) {
      for (uint64_t o = o0; o < o1; ++o)
        if (oc[o].b < 0 || oc[o].b >= max_b + 1) std::fill(N + o * KV, N + (o + 1) * KV, kEmpty);
    });
    // Offsets reach K / 2 cells either side (odd K), or 0 .. K - 1 (even K): the dense box's margin.
    const int64_t shift = K % 2 == 1 ? K / 2 : 0, margin = K % 2 == 1 ? 2 * (K / 2) : K - 1;
    pool.ParallelFor(batches, 1, [&](uint64_t b0, uint64_t b1) {
      std::vector<uint64_t> slots, occupied;
      std::vector<uint32_t> before, by_cell;
      for (uint64_t b = b0; b < b1; ++b) {
        const uint32_t* rows = in.rows.data() + in.start[b];
        const uint32_t nr = in.start[b + 1] - in.start[b];
        const uint32_t* outs = out.rows.data() + out.start[b];
        const uint32_t no = out.start[b + 1] - out.start[b];
        if (no == 0) continue;
        if (nr == 0) {
          for (uint32_t q = 0; q < no; ++q) std::fill(N + uint64_t{outs[q]} * KV, N + uint64_t{outs[q] + 1} * KV, kEmpty);
          continue;
        }
        int64_t lo[3], hi[3];
        for (int a = 0; a < 3; ++a) lo[a] = INT64_MAX, hi[a] = INT64_MIN;
        for (uint32_t r = 0; r < nr; ++r) {
          const Coord& c = ic[rows[r]];
          const int64_t v[3] = {c.x, c.y, c.z};
          for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], v[a]), hi[a] = std::max(hi[a], v[a]);
        }
        bool local = true;
        for (int a = 0; a < 3; ++a) local = local && (hi[a] - lo[a]) / in_stride < kAxisCells;
        for (uint32_t r = 0; r < nr && local; ++r) {
          const Coord& c = ic[rows[r]];
          local = (c.x - lo[0]) % in_stride == 0 && (c.y - lo[1]) % in_stride == 0 && (c.z - lo[2]) % in_stride == 0;
        }
        if (!local) {
          for (uint32_t q = 0; q < no; ++q) hashed(outs[q]);
          continue;
        }
        // Each output row's neighbours through find(x, y, z) (input-stride cells from lo).
        // A submanifold map of distinct coordinates is symmetric: o's neighbour at offset d is j
        // exactly when j's at -d is o, so the lower half of the offsets fills both rows (both
        // are this element's, written by this task only). Only where every input row is also an
        // output row (n == nin): a row past max_out has no row of the map to write.
        auto Lookups = [&](const uint32_t* outs, uint32_t no, bool distinct, auto&& find) {
          const bool symmetric = self && distinct && n == nin;
          const uint32_t searched = symmetric ? KV / 2 : KV;
          if (symmetric)
            for (uint32_t q = 0; q < no; ++q) {
              uint32_t* dst = N + uint64_t{outs[q]} * KV;
              std::fill(dst, dst + KV, kEmpty);
              dst[KV / 2] = outs[q];
            }
          uint32_t scratch = 0;
          for (uint32_t q = 0; q < no; ++q) {
            const Coord& o = oc[outs[q]];
            uint32_t* dst = N + uint64_t{outs[q]} * KV;
            const int64_t rel[3] = {int64_t{o.x} - lo[0], int64_t{o.y} - lo[1], int64_t{o.z} - lo[2]};
            if (rel[0] % in_stride != 0 || rel[1] % in_stride != 0 || rel[2] % in_stride != 0) {
              std::fill(dst, dst + KV, kEmpty);  // off the inputs' lattice: no neighbour at any offset
              continue;
            }
            const int64_t base[3] = {rel[0] / in_stride, rel[1] / in_stride, rel[2] / in_stride};
            for (uint32_t k = 0; k < searched; ++k) {
              const uint32_t j = find(base[0] + off[k][0], base[1] + off[k][1], base[2] + off[k][2]);
              dst[k] = j;  // kEmpty where absent: what the symmetric fill put there
              if (symmetric) {
                // The mirrored entry, written to a scratch word where j is absent (no branch).
                uint32_t* mirror = j != kEmpty ? N + uint64_t{j} * KV + (KV - 1 - k) : &scratch;
                *mirror = outs[q];
              }
            }
          }
        };
        // The element's input rows by cell (x, y, z in input-stride cells from lo): a dense
        // bitmap over its box where that is small (every fruitlet's at 0.03 voxels), else a hash
        // table. Both keep the first (smallest) row of equal coordinates.
        const int64_t ex = (hi[0] - lo[0]) / in_stride + 1 + margin, ey = (hi[1] - lo[1]) / in_stride + 1 + margin,
                      ez = (hi[2] - lo[2]) / in_stride + 1 + margin;
        bool distinct = true;
        if (uint64_t(ex) * uint64_t(ey) * uint64_t(ez) <= kDenseCells) {
          const uint64_t cells = uint64_t(ex) * uint64_t(ey) * uint64_t(ez), words = (cells + 63) / 64;
          occupied.assign(words, 0);
          auto cell_of = [&](const Coord& c) {
            return uint64_t((c.x - lo[0]) / in_stride + shift) +
                   uint64_t(ex) * (uint64_t((c.y - lo[1]) / in_stride + shift) +
                                   uint64_t(ey) * uint64_t((c.z - lo[2]) / in_stride + shift));
          };
          for (uint32_t r = 0; r < nr; ++r) {
            const uint64_t cell = cell_of(ic[rows[r]]), bit = uint64_t{1} << (cell & 63);
            distinct = distinct && !(occupied[cell >> 6] & bit);
            occupied[cell >> 6] |= bit;
          }
          before.resize(words);
          uint32_t count = 0;
          for (uint64_t w = 0; w < words; ++w) before[w] = count, count += uint32_t(__builtin_popcountll(occupied[w]));
          auto rank = [&](uint64_t cell) {
            return before[cell >> 6] + uint32_t(__builtin_popcountll(occupied[cell >> 6] & ((uint64_t{1} << (cell & 63)) - 1)));
          };
          by_cell.assign(size_t{count} + 1, kEmpty);  // one past the last: what an absent cell reads
          for (uint32_t r = 0; r < nr; ++r) {  // ascending rows: the first of equal coordinates stays
            uint32_t& slot = by_cell[rank(cell_of(ic[rows[r]]))];
            if (slot == kEmpty) slot = rows[r];
          }
          Lookups(outs, no, distinct, [&](int64_t x, int64_t y, int64_t z) {
            x += shift, y += shift, z += shift;
            const bool inside = uint64_t(x) < uint64_t(ex) && uint64_t(y) < uint64_t(ey) && uint64_t(z) < uint64_t(ez);
            const uint64_t cell = inside ? uint64_t(x) + uint64_t(ex) * (uint64_t(y) + uint64_t(ey) * uint64_t(z)) : 0;
            const bool present = inside && ((occupied[cell >> 6] >> (cell & 63)) & 1);
            return present ? by_cell[rank(cell)] : kEmpty;
          });
          continue;
        }
        uint32_t bits = 6;
        while ((1u << bits) < 16 * nr) ++bits;  // at most a sixteenth full: short probe chains
        const uint32_t slot_mask = (1u << bits) - 1;
        slots.assign(size_t{1} << bits, kFree);
        auto slot_of = [&](uint32_t key) { return (key * 0x9E3779B1u) >> (32 - bits); };
        auto key_of = [&](int64_t x, int64_t y, int64_t z) { return uint32_t(x | (y << 10) | (z << 20)); };
        for (uint32_t r = 0; r < nr; ++r) {  // ascending rows: the first of equal coordinates stays
          const Coord& c = ic[rows[r]];
          const uint32_t key = key_of((c.x - lo[0]) / in_stride, (c.y - lo[1]) / in_stride, (c.z - lo[2]) / in_stride);
          uint32_t h = slot_of(key);
          while (slots[h] != kFree && uint32_t(slots[h] >> 32) != key) h = (h + 1) & slot_mask;
          if (slots[h] == kFree)
            slots[h] = uint64_t{key} << 32 | rows[r];
          else
            distinct = false;
        }
        Lookups(outs, no, distinct, [&](int64_t x, int64_t y, int64_t z) {
          const bool inside = x >= 0 && x < kAxisCells && y >= 0 && y < kAxisCells && z >= 0 && z < kAxisCells;
          if (!inside) return kEmpty;
          const uint32_t key = key_of(x, y, z);
          for (uint32_t h = slot_of(key);; h = (h + 1) & slot_mask) {
            const uint64_t v = slots[h];
            if (v == kFree) return kEmpty;
            if (uint32_t(v >> 32) == key) return uint32_t(v);
          }
        });
      }
    });
  }, "kernel_map");
}

}  // namespace pomona
