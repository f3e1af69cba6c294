// KernelMap on the native CPU backend. Each batch element's input voxels are indexed on their own
// (a fruitlet's few hundred voxels in a few KiB, which stay in L1) instead of through the whole
// batch's table and coordinates (megabytes, a cache miss a probe): by column (x, y) where the
// element's box has at most 2^16 columns, each output row scanning the K runs of K columns its
// offsets reach; else a hash table of packed local coordinates. Batch elements run across the
// thread pool. An element wider than the packed key (or off its stride's lattice) takes the
// batch's table instead; every path keeps the smallest row among equal coordinates.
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
// Boxes up to 2^16 columns (256 KiB of column starts) take the column index.
constexpr uint64_t kColumnCells = uint64_t{1} << 16;

// Coordinates in cells of the input stride s > 0 (a shift where s is a power of two, as every
// level's is): On(v) when v is on the lattice, Cells(v) = v / s there.
struct Lattice {
  int32_t s;
  int shift;
  explicit Lattice(int32_t stride)
      : s(stride), shift(stride > 0 && (stride & (stride - 1)) == 0 ? __builtin_ctz(uint32_t(stride)) : -1) {}
  bool On(int64_t v) const { return shift >= 0 ? (v & (int64_t{s} - 1)) == 0 : v % s == 0; }
  int64_t Cells(int64_t v) const { return shift >= 0 ? v >> shift : v / s; }
};

// A row of a column index: its cell from the element's corner.
struct Entry {
  int32_t x, y, z;
  uint32_t row;
};

// Rows by column (x, y): entries[col[x + ex * y] .. col[x + ex * y + 1]), ascending rows within a
// column. cells[r] is row rows[r]'s cell; columns = ex * ey.
void IndexColumns(const std::vector<std::array<int32_t, 3>>& cells, const uint32_t* rows, uint32_t nr, int64_t ex,
                  uint64_t columns, std::vector<uint32_t>& col, std::vector<Entry>& entries) {
  col.assign(columns + 1, 0);
  for (uint32_t r = 0; r < nr; ++r) ++col[cells[r][0] + ex * cells[r][1]];
  for (uint64_t c = 1; c < columns; ++c) col[c] += col[c - 1];  // each column's end
  entries.resize(nr);
  for (uint32_t r = nr; r-- > 0;)  // descending into each column's end: its start is left
    entries[--col[cells[r][0] + ex * cells[r][1]]] = {cells[r][0], cells[r][1], cells[r][2], rows[r]};
  col[columns] = nr;
}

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
    const Lattice lattice(in_stride);
    const Buckets in(ic, nin, batches), out(oc, n, batches);
    // Output rows of a batch id no input has find nothing.
    pool.ParallelFor(n, 1024, [&](uint64_t o0, uint64_t o1) {
      for (uint64_t o = o0; o < o1; ++o)
        if (oc[o].b < 0 || oc[o].b >= max_b + 1) std::fill(N + o * KV, N + (o + 1) * KV, kEmpty);
    });
    pool.ParallelFor(batches, 1, [&](uint64_t b0, uint64_t b1) {
      std::vector<uint64_t> slots;
      std::vector<uint32_t> col;
      std::vector<Entry> entries;
      std::vector<std::array<int32_t, 3>> cells;  // each input row's cell from lo
      // An output row is built here first, the slot past its offsets taking entries out of reach.
      std::vector<uint32_t> row_buffer(KV + 1);
      uint32_t* row = row_buffer.data();
      std::vector<std::array<int32_t, 3>> out_cells;
      // K = 2 where the element's outputs lie on the lattice of twice the input stride (as a
      // downsampling's do) and its inputs on the input stride's: each input is the neighbour of
      // the outputs at its parent cell only (at the offset its cell's parity names), so each
      // input row looks up that one cell among the outputs, by column, instead of every output
      // searching its 8 cells. Inputs go in descending order (the smallest row of equal
      // coordinates written last); every output at the parent cell takes the input. False
      // where the lattices do not hold (or the outputs' box has too many columns).
      const Lattice parent(2 * in_stride);
      auto Parents = [&](const uint32_t* outs, uint32_t no, const uint32_t* rows, uint32_t nr, const int64_t* lo) {
        if (!lattice.On(lo[0]) || !lattice.On(lo[1]) || !lattice.On(lo[2])) return false;
        int64_t olo[3] = {INT64_MAX, INT64_MAX, INT64_MAX}, ohi[3] = {INT64_MIN, INT64_MIN, INT64_MIN};
        for (uint32_t q = 0; q < no; ++q) {
          const Coord& o = oc[outs[q]];
          const int64_t v[3] = {o.x, o.y, o.z};
          for (int a = 0; a < 3; ++a) {
            if (!parent.On(v[a])) return false;
            olo[a] = std::min(olo[a], v[a]), ohi[a] = std::max(ohi[a], v[a]);
          }
        }
        const int64_t ex = parent.Cells(ohi[0] - olo[0]) + 1, ey = parent.Cells(ohi[1] - olo[1]) + 1;
        if (parent.Cells(ohi[2] - olo[2]) >= INT32_MAX || uint64_t(ex) * uint64_t(ey) > kColumnCells) return false;
        out_cells.resize(no);
        for (uint32_t q = 0; q < no; ++q) {
          const Coord& o = oc[outs[q]];
          out_cells[q] = {int32_t(parent.Cells(o.x - olo[0])), int32_t(parent.Cells(o.y - olo[1])), int32_t(parent.Cells(o.z - olo[2]))};
          std::fill(N + uint64_t{outs[q]} * KV, N + uint64_t{outs[q] + 1} * KV, kEmpty);
        }
        IndexColumns(out_cells, outs, no, ex, uint64_t(ex) * uint64_t(ey), col, entries);
        for (uint32_t r = nr; r-- > 0;) {
          const Coord& c = ic[rows[r]];
          const int64_t v[3] = {c.x, c.y, c.z};
          int64_t cell[3];
          uint32_t k = 0;
          bool inside = true;
          for (int a = 0; a < 3; ++a) {
            const int64_t odd = lattice.Cells(v[a]) & 1;  // the offset on this axis (cells of one stride)
            k += uint32_t(odd) << a;
            cell[a] = parent.Cells(v[a] - odd * in_stride - olo[a]);
            inside = inside && v[a] - odd * in_stride >= olo[a];
          }
          if (!inside || cell[0] >= ex || cell[1] >= ey) continue;
          const uint64_t c0 = uint64_t(cell[0] + ex * cell[1]);
          for (uint32_t e = col[c0]; e < col[c0 + 1]; ++e)
            if (entries[e].z == cell[2]) N[uint64_t{entries[e].row} * KV + k] = rows[r];
        }
        return true;
      };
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
        for (int a = 0; a < 3; ++a) local = local && lattice.Cells(hi[a] - lo[a]) < kAxisCells;
        cells.resize(nr);
        for (uint32_t r = 0; r < nr && local; ++r) {
          const Coord& c = ic[rows[r]];
          const int64_t rel[3] = {c.x - lo[0], c.y - lo[1], c.z - lo[2]};
          local = lattice.On(rel[0]) && lattice.On(rel[1]) && lattice.On(rel[2]);
          cells[r] = {int32_t(lattice.Cells(rel[0])), int32_t(lattice.Cells(rel[1])), int32_t(lattice.Cells(rel[2]))};
        }
        if (!local) {
          for (uint32_t q = 0; q < no; ++q) hashed(outs[q]);
          continue;
        }
        // The element's input rows by column (x, y in input-stride cells from lo) where its box
        // has few enough columns (a fruitlet's few hundred voxels over a few thousand columns,
        // whose starts stay in L1), else a hash table. Columns of one y are adjacent in the
        // order, so the K columns an output row reaches at one y are one run of entries, and
        // only each entry's z decides its offset.
        const int64_t ex = lattice.Cells(hi[0] - lo[0]) + 1, ey = lattice.Cells(hi[1] - lo[1]) + 1;
        if (K == 2 && Parents(outs, no, rows, nr, lo)) continue;
        if (uint64_t(ex) * uint64_t(ey) <= kColumnCells) {
          const uint64_t columns = uint64_t(ex) * uint64_t(ey);
          IndexColumns(cells, rows, nr, ex, columns, col, entries);
          // A submanifold map of distinct coordinates is symmetric: o's neighbour at offset d is
          // j exactly when j's at -d is o. So each row scans only the runs at dy >= 0 (at dy = 0
          // only the entries after its own) and fills both rows. Only where every input row is
          // an output row (a row past max_out has no row of the map to write).
          bool symmetric = self && n == nin;
          for (uint64_t c = 0; c < columns && symmetric; ++c)
            for (uint32_t e = col[c]; e < col[c + 1] && symmetric; ++e)
              for (uint32_t f = e + 1; f < col[c + 1]; ++f) symmetric = symmetric && entries[f].z != entries[e].z;
          if (symmetric) {
            for (uint32_t q = 0; q < no; ++q) {
              uint32_t* dst = N + uint64_t{outs[q]} * KV;
              std::fill(dst, dst + KV, kEmpty);
              dst[KV / 2] = outs[q];
            }
            const int64_t h = K / 2;
            uint32_t scratch[2];
            for (uint32_t p = 0; p < nr; ++p) {
              const Entry me = entries[p];
              const int64_t xa = std::max<int64_t>(me.x - h, 0), xb = std::min<int64_t>(me.x + h + 1, ex);
              for (uint32_t ky = uint32_t(h); ky < K; ++ky) {
                const int64_t y = me.y + int64_t(ky) - h;
                if (y >= ey) break;
                const uint32_t* run = col.data() + uint64_t(y) * uint64_t(ex);
                const uint32_t first = ky == uint32_t(h) ? std::max(run[xa], p + 1) : run[xa];
                for (uint32_t e = first; e < run[xb]; ++e) {
                  const Entry& en = entries[e];
                  const uint64_t kz = uint64_t(int64_t{en.z} - me.z + h);
                  const uint32_t k = uint32_t(en.x - me.x + h) + K * (ky + K * uint32_t(kz));
                  const bool hit = kz < K;  // the mirrored entry too; a miss writes scratch
                  *(hit ? N + uint64_t{me.row} * KV + k : scratch) = en.row;
                  *(hit ? N + uint64_t{en.row} * KV + (KV - 1 - k) : scratch + 1) = me.row;
                }
              }
            }
            continue;
          }
          // Else each output row scans the K runs of K columns its offsets reach, built in `row`
          // first. A run is read backwards, so the smallest row of equal coordinates is written
          // last and stays.
          const int64_t d0 = K % 2 == 1 ? -int64_t(K / 2) : 0;  // the first offset an axis
          for (uint32_t q = 0; q < no; ++q) {
            const Coord& o = oc[outs[q]];
            std::fill(row, row + KV, kEmpty);
            const int64_t rel[3] = {int64_t{o.x} - lo[0], int64_t{o.y} - lo[1], int64_t{o.z} - lo[2]};
            const int64_t x0 = lattice.Cells(rel[0]) + d0, y0 = lattice.Cells(rel[1]) + d0, z0 = lattice.Cells(rel[2]) + d0;
            const int64_t xa = std::max<int64_t>(x0, 0), xb = std::min<int64_t>(x0 + K, ex);  // columns [xa, xb)
            // Off the inputs' lattice: no neighbour at any offset.
            const bool on = lattice.On(rel[0]) && lattice.On(rel[1]) && lattice.On(rel[2]);
            for (uint32_t ky = 0; ky < K && on && xa < xb; ++ky) {
              const int64_t y = y0 + ky;
              if (y < 0 || y >= ey) continue;
              const uint32_t* run = col.data() + uint64_t(y) * uint64_t(ex);
              for (uint32_t e = run[xb]; e-- > run[xa];) {
                const Entry& en = entries[e];
                const uint64_t kz = uint64_t(int64_t{en.z} - z0);
                row[kz < K ? uint32_t(en.x - x0) + K * (ky + K * uint32_t(kz)) : KV] = en.row;
              }
            }
            std::copy(row, row + KV, N + uint64_t{outs[q]} * KV);
          }
          continue;
        }
        // A hash table of packed local coordinates, at most a sixteenth full (short probe chains).
        uint32_t bits = 6;
        while ((1u << bits) < 16 * nr) ++bits;
        const uint32_t slot_mask = (1u << bits) - 1;
        slots.assign(size_t{1} << bits, kFree);
        auto slot_of = [&](uint32_t key) { return (key * 0x9E3779B1u) >> (32 - bits); };
        auto key_of = [&](int64_t x, int64_t y, int64_t z) { return uint32_t(x | (y << 10) | (z << 20)); };
        for (uint32_t r = 0; r < nr; ++r) {  // ascending rows: the first of equal coordinates stays
          const uint32_t key = key_of(cells[r][0], cells[r][1], cells[r][2]);
          uint32_t h = slot_of(key);
          while (slots[h] != kFree && uint32_t(slots[h] >> 32) != key) h = (h + 1) & slot_mask;
          if (slots[h] == kFree) slots[h] = uint64_t{key} << 32 | rows[r];
        }
        auto find = [&](int64_t x, int64_t y, int64_t z) {
          const bool inside = x >= 0 && x < kAxisCells && y >= 0 && y < kAxisCells && z >= 0 && z < kAxisCells;
          if (!inside) return kEmpty;
          const uint32_t key = key_of(x, y, z);
          for (uint32_t h = slot_of(key);; h = (h + 1) & slot_mask) {
            const uint64_t v = slots[h];
            if (v == kFree) return kEmpty;
            if (uint32_t(v >> 32) == key) return uint32_t(v);
          }
        };
        for (uint32_t q = 0; q < no; ++q) {
          const Coord& o = oc[outs[q]];
          uint32_t* dst = N + uint64_t{outs[q]} * KV;
          const int64_t rel[3] = {int64_t{o.x} - lo[0], int64_t{o.y} - lo[1], int64_t{o.z} - lo[2]};
          if (!lattice.On(rel[0]) || !lattice.On(rel[1]) || !lattice.On(rel[2])) {
            std::fill(dst, dst + KV, kEmpty);  // off the inputs' lattice: no neighbour at any offset
            continue;
          }
          for (uint32_t k = 0; k < KV; ++k)
            dst[k] = find(lattice.Cells(rel[0]) + off[k][0], lattice.Cells(rel[1]) + off[k][1], lattice.Cells(rel[2]) + off[k][2]);
        }
      }
    });
  }, "kernel_map");
}

}  // namespace pomona
