// VoxelGrid, native: the 3 shader passes (bounds, hash insert, compaction) per segment; segments across the pool.
#include <algorithm>
#include <bit>
#include <cmath>

#include "kernels/cloud/voxel_grid.h"
#include "runtime/thread_pool.h"

namespace pomona {
namespace {

constexpr uint32_t kNone = 0xffffffffu;
constexpr float kFix = 524288.0f;  // 2^19, as voxel_insert.comp / voxel_compact.comp

uint32_t Order(float f) {  // cloud.glsl float_order
  const uint32_t b = std::bit_cast<uint32_t>(f);
  return (b & 0x80000000u) ? ~b : (b | 0x80000000u);
}
float Unorder(uint32_t u) { return std::bit_cast<float>((u & 0x80000000u) ? (u & 0x7fffffffu) : ~u); }
uint32_t ToUint(float v) { return v > 0.f ? static_cast<uint32_t>(v) : 0u; }  // v < 2^32 here

bool Overflow(const float mn[3], const float mx[3], float inv) {  // voxel.glsl voxel_overflow
  uint64_t d[3];
  for (int a = 0; a < 3; ++a) {
    const float e = (mx[a] - mn[a]) * inv;
    if (e >= 2147483647.0f) return true;
    d[a] = uint64_t(ToUint(e) + 1u);
  }
  const uint64_t xy = d[0] * d[1];
  return xy > 0xffffffffull || xy * d[2] > 2147483647ull;
}

}  // namespace

Status VoxelGrid::RecordNative(Stream& s, const CloudLayoutBuffers& L, VoxelWorkspace& ws, const Buffer& pts_in,
                               Buffer& pts_out, Buffer& counts) const {
  const CloudSegmentGpu* segs = HostPtr<const CloudSegmentGpu>(*L.segs);
  const float* P = HostPtr<const float>(pts_in);
  float* out = HostPtr<float>(pts_out);
  uint32_t* C = HostPtr<uint32_t>(counts);
  auto U = [](const std::unique_ptr<Buffer>& b) { return HostPtr<uint32_t>(*b); };
  uint32_t *bmin = U(ws.bmin), *bmax = U(ws.bmax), *tkey = U(ws.tkey), *tacc = U(ws.tacc), *slot_of = U(ws.slot_of);
  const uint32_t nsegs = L.nsegs;
  const float inv = inv_, leaf = leaf_;
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    pool.ParallelFor(nsegs, 1, [&](uint64_t s0, uint64_t s1) {
      for (uint64_t j = s0; j < s1; ++j) {
        const CloudSegmentGpu& sg = segs[j];
        const uint32_t start = sg.start, cap = sg.capacity, toff = sg.table_off, tsize = sg.table_size;
        // Pass 1: bounds over the live points, as order-preserving bits.
        uint32_t omn[3] = {kNone, kNone, kNone}, omx[3] = {0, 0, 0};
        for (uint32_t e = 0; e < cap; ++e) {
          const float* q = P + 4 * uint64_t(start + e);
          if (q[3] == 0.f) continue;
          for (int a = 0; a < 3; ++a) omn[a] = std::min(omn[a], Order(q[a])), omx[a] = std::max(omx[a], Order(q[a]));
        }
        float mn[3], mx[3];
        for (int a = 0; a < 3; ++a) {
          bmin[4 * j + a] = omn[a], bmax[4 * j + a] = omx[a];
          mn[a] = Unorder(omn[a]), mx[a] = Unorder(omx[a]);
        }
        bmin[4 * j + 3] = kNone, bmax[4 * j + 3] = 0;
        const bool overflow = Overflow(mn, mx, inv);
        // Pass 2: open-addressing insert into this segment's table region (key, leader; count, fixed-point sums).
        std::fill(tkey + 2 * uint64_t(toff), tkey + 2 * uint64_t(toff + tsize), kNone);
        std::fill(tacc + 4 * uint64_t(toff), tacc + 4 * uint64_t(toff + tsize), 0u);
        const bool live = omn[0] != kNone;  // else the bounds are NaN and no point is inserted
        float fmn[3] = {0.f, 0.f, 0.f};
        uint32_t div[3] = {1u, 1u, 1u};
        for (int a = 0; a < 3 && live; ++a) {
          fmn[a] = std::floor(mn[a] * inv);
          div[a] = uint32_t(int32_t(std::floor(mx[a] * inv)) - int32_t(fmn[a])) + 1u;
        }
        for (uint32_t e = 0; e < cap; ++e) {
          const uint32_t i = start + e;
          const float* q = P + 4 * uint64_t(i);
          uint32_t found = kNone;
          if (q[3] != 0.f && !overflow) {
            float t[3], f[3];
            uint32_t ijk[3];
            for (int a = 0; a < 3; ++a)
              t[a] = q[a] * inv, f[a] = std::floor(t[a]), ijk[a] = uint32_t(int32_t(f[a] - fmn[a]));
            const uint32_t key = ijk[0] + ijk[1] * div[0] + ijk[2] * div[0] * div[1];
            const uint32_t h = (key * 2654435761u) & (tsize - 1u);
            for (uint32_t probe = 0; probe < tsize; ++probe) {
              const uint32_t slot = toff + ((h + probe) & (tsize - 1u));
              uint32_t& k = tkey[2 * uint64_t(slot)];
              if (k == kNone) k = key;
              if (k == key) { found = slot; break; }
            }
            if (found != kNone) {  // count, sums of the offsets inside the voxel, leader bid
              uint32_t* acc = tacc + 4 * uint64_t(found);
              acc[0] += 1u;
              for (int a = 0; a < 3; ++a) acc[1 + a] += std::min(ToUint((t[a] - f[a]) * kFix), 524287u);
              tkey[2 * uint64_t(found) + 1] = std::min(tkey[2 * uint64_t(found) + 1], i);
            }
          }
          slot_of[i] = found;
        }
        // Pass 3: one centroid per voxel at its leader (lowest slot) from the segment's first slot, or copy-through.
        const bool copy = live && overflow;
        uint32_t pos = 0;
        for (uint32_t e = 0; e < cap; ++e) {
          const uint32_t i = start + e, sl = slot_of[i];
          const float* q = P + 4 * uint64_t(i);
          float* o = out + 4 * uint64_t(start + pos);
          if (q[3] == 0.f) continue;
          if (copy) {
            o[0] = q[0], o[1] = q[1], o[2] = q[2], o[3] = 1.f, ++pos;
          } else if (sl != kNone && tkey[2 * uint64_t(sl) + 1] == i) {
            const uint32_t* acc = tacc + 4 * uint64_t(sl);
            const float c = float(acc[0]);
            for (int a = 0; a < 3; ++a) o[a] = (std::floor(q[a] * inv) + float(acc[1 + a]) * (1.0f / kFix) / c) * leaf;
            o[3] = 1.f, ++pos;
          }
        }
        C[j] = pos;
      }
    });
  }, "voxel_grid");
  return {};
}

}  // namespace pomona
