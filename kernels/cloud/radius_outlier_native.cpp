// RadiusOutlier, native: the shader's hash grid on the host, one segment per pool task. Cells
// and the counting rule are the shader's, so the kept set is the Reference's (PCL's) exactly.
#include <algorithm>
#include <array>
#include <cmath>

#include "kernels/cloud/radius_outlier.h"
#include "runtime/thread_pool.h"

namespace pomona {

namespace {

using Cell = std::array<int32_t, 3>;

uint32_t CellHash(const Cell& c) {
  uint32_t h = static_cast<uint32_t>(c[0]) * 0x9E3779B1u;
  h ^= static_cast<uint32_t>(c[1]) * 0x85EBCA77u;
  h = (h << 13) | (h >> 19);
  h ^= static_cast<uint32_t>(c[2]) * 0xC2B2AE3Du;
  h ^= h >> 16;
  h *= 0x85EBCA6Bu;
  h ^= h >> 13;
  return h;
}

// One segment: p holds n vec4 points; keep[e] = 1 when point e has >= need points within r2.
void GridCount(const float* p, uint32_t n, float r2, float inv, uint32_t need, uint32_t* keep) {
  constexpr uint32_t kNone = 0xFFFFFFFFu;
  std::vector<Cell> cell(n);
  std::vector<std::array<float, 3>> frac(n);  // position inside the cell, in cell units
  for (uint32_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) {
      const float t = std::clamp(p[4 * i + a] * inv, -1.0e9f, 1.0e9f);
      cell[i][a] = static_cast<int32_t>(std::floor(t));
      frac[i][a] = t - std::floor(t);
    }
  uint32_t tsize = 64;
  while (tsize < 2 * n) tsize <<= 1;
  std::vector<uint32_t> rep(tsize, kNone), head(tsize, kNone), next(n, kNone);
  auto find = [&](const Cell& c, bool claim, uint32_t me) -> uint32_t {
    uint32_t h = CellHash(c) & (tsize - 1);
    for (uint32_t probe = 0; probe < tsize; ++probe, h = (h + 1) & (tsize - 1)) {
      if (rep[h] == kNone) {
        if (!claim) return kNone;
        rep[h] = me;
        return h;
      }
      if (cell[rep[h]] == c) return h;
    }
    return kNone;
  };
  for (uint32_t i = 0; i < n; ++i) {
    const uint32_t slot = find(cell[i], true, i);
    next[i] = head[slot];
    head[slot] = i;
  }
  // Cell by cell, so that a cell's 27 neighbour lookups serve all of its points.
  for (uint32_t h = 0; h < tsize; ++h) {
    if (rep[h] == kNone) continue;
    const Cell& cc = cell[rep[h]];
    uint32_t nb[27];
    for (int o = 0; o < 27; ++o) {
      const int oo = (o + 13) % 27;  // own cell first
      nb[o] = find({cc[0] + oo % 3 - 1, cc[1] + (oo / 3) % 3 - 1, cc[2] + oo / 9 - 1}, false, 0);
    }
    for (uint32_t i = head[h]; i != kNone; i = next[i]) {
      const float qx = p[4 * i], qy = p[4 * i + 1], qz = p[4 * i + 2];
      uint32_t c = 0;
      for (int o = 0; o < 27 && c < need; ++o) {
        if (nb[o] == kNone) continue;
        const int oo = (o + 13) % 27;
        const int d[3] = {oo % 3 - 1, (oo / 3) % 3 - 1, oo / 9 - 1};
        float g2 = 0;
        for (int a = 0; a < 3; ++a) {
          const float g = d[a] < 0 ? frac[i][a] : d[a] > 0 ? 1.f - frac[i][a] : 0.f;
          g2 += g * g;
        }
        if (g2 > 1.f) continue;  // the cell's box lies beyond the radius (the shader's rule)
        for (uint32_t j = head[nb[o]]; j != kNone && c < need; j = next[j]) {
          const float dx = qx - p[4 * j], dy = qy - p[4 * j + 1], dz = qz - p[4 * j + 2];
          float d2 = dx * dx;
          d2 = d2 + dy * dy;
          d2 = d2 + dz * dz;
          c += d2 <= r2;
        }
      }
      keep[i] = c >= need;
    }
  }
}

}  // namespace

Status RadiusOutlier::RecordNative(Stream& s, const CloudLayoutBuffers& L, const Buffer& pts, const Buffer& counts,
                                   Buffer& keep) const {
  const CloudSegmentGpu* segs = HostPtr<const CloudSegmentGpu>(*L.segs);
  const float* P = HostPtr<const float>(pts);
  const uint32_t* C = HostPtr<const uint32_t>(counts);
  uint32_t* K = HostPtr<uint32_t>(keep);
  const uint32_t nsegs = L.nsegs, need = need_;
  const float r2 = r2_, inv = inv_cell_;
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    pool.ParallelFor(nsegs, 1, [&](uint64_t s0, uint64_t s1) {
      for (uint64_t j = s0; j < s1; ++j) {
        const CloudSegmentGpu& sg = segs[j];
        const uint32_t cnt = std::min(C[j], sg.capacity);
        GridCount(P + 4 * uint64_t(sg.start), cnt, r2, inv, need, K + sg.start);
        std::fill(K + sg.start + cnt, K + sg.start + sg.capacity, 0u);
      }
    });
  }, "radius_outlier");
  return {};
}

}  // namespace pomona
