#include "kernels/cloud/voxel_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "runtime/schedule.h"

namespace pomona {

namespace {
struct BoundsPush {
  uint32_t n;
  static constexpr const char* kFields = "n";
};
struct InsertPush {
  uint32_t n;
  float inv;
  static constexpr const char* kFields = "n inv";
};
struct CompactPush {
  uint32_t nseg;
  float inv, leaf;
  static constexpr const char* kFields = "nseg inv leaf";
};
struct ChunkCountPush {
  uint32_t nchunks;
  float inv;
  static constexpr const char* kFields = "nchunks inv";
};
struct ChunkScanPush {
  uint32_t nseg;
  static constexpr const char* kFields = "nseg";
};
struct ChunkWritePush {
  uint32_t nchunks;
  float inv, leaf;
  static constexpr const char* kFields = "nchunks inv leaf";
};
}  // namespace

Result<VoxelGrid> VoxelGrid::Create(std::shared_ptr<Context> ctx, float leaf) {
  if (!(leaf > 0.f)) return Fail("voxel_grid: leaf size must be positive");
  VoxelGrid op;
  op.ctx_ = ctx;
  op.inv_ = 1.0f / leaf;  // as Eigen::Array4f::Ones() / leaf_size_ in pcl::VoxelGrid
  op.leaf_ = leaf;
  POMONA_ASSIGN(op.bounds_, Kernel::Create(ctx, KernelSpec::For<BoundsPush>("voxel_bounds", 4, {op.wg_, op.per_})));
  POMONA_ASSIGN(op.insert_, Kernel::Create(ctx, KernelSpec::For<InsertPush>("voxel_insert", 8, {op.wg_, op.per_})));
  if (ctx->gpu_schedule()) {
    // A GPU's schedule for pass 3: a workgroup per chunk of kCloudChunk slots, not per segment.
    static_assert(kCloudChunk == 128 * 8);
    if (WorkgroupLimit(*ctx, 128) < 128) return Fail("voxel_grid: the device's workgroups are under 128 invocations");
    POMONA_ASSIGN(op.chunk_count_, Kernel::Create(ctx, KernelSpec::For<ChunkCountPush>("voxel_compact_count", 9, {128u, 8u})));
    POMONA_ASSIGN(op.chunk_scan_, Kernel::Create(ctx, KernelSpec::For<ChunkScanPush>("voxel_compact_scan", 4, {64u})));
    POMONA_ASSIGN(op.chunk_write_, Kernel::Create(ctx, KernelSpec::For<ChunkWritePush>("voxel_compact_write", 10, {128u, 8u})));
  } else {
    POMONA_ASSIGN(op.compact_, Kernel::Create(ctx, KernelSpec::For<CompactPush>("voxel_compact", 9, {op.cwg_, op.cper_})));
  }
  return op;
}

Result<VoxelWorkspace> VoxelGrid::MakeWorkspace(const CloudLayoutBuffers& L) const {
  VoxelWorkspace ws;
  const uint64_t segs = std::max<uint32_t>(L.nsegs, 1), tslots = std::max<uint32_t>(L.table_slots, 1);
  POMONA_TRY(CheckCloudRange(*ctx_, tslots, 16, "voxel_grid hash table"));
  POMONA_ASSIGN(ws.bmin, Buffer::Create(ctx_, segs * 16));
  POMONA_ASSIGN(ws.bmax, Buffer::Create(ctx_, segs * 16));
  POMONA_ASSIGN(ws.tkey, Buffer::Create(ctx_, tslots * 8));
  POMONA_ASSIGN(ws.tacc, Buffer::Create(ctx_, tslots * 16));
  POMONA_ASSIGN(ws.slot_of, Buffer::Create(ctx_, std::max<uint64_t>(L.slots, 1) * 4));
  return ws;
}

Status VoxelGrid::Record(Stream& s, const CloudLayoutBuffers& L, VoxelWorkspace& ws, const Buffer& pts_in,
                         Buffer& pts_out, Buffer& counts) const {
  POMONA_TRY(CheckCloudRange(*ctx_, L.slots, 16, "voxel_grid"));
  if (pts_in.bytes() < uint64_t(L.slots) * 16 || pts_out.bytes() < uint64_t(L.slots) * 16 ||
      counts.bytes() < uint64_t(L.nsegs) * 4)
    return Fail("voxel_grid: buffers smaller than the layout");
  if (L.nsegs == 0 || L.slots == 0) return {};
  if (s.native()) return RecordNative(s, L, ws, pts_in, pts_out, counts);
  if (L.nsegs > ctx_->caps().max_workgroup_count[0]) return Fail("voxel_grid: too many segments for one dispatch");
  const uint64_t per_group = uint64_t(wg_) * per_;
  const uint32_t n = L.slots, groups = DispatchGroups(n, per_group);
  s.Fill(*ws.bmin, 0xffffffffu);
  s.Fill(*ws.bmax, 0u);
  s.Fill(*ws.tkey, 0xffffffffu);
  s.Fill(*ws.tacc, 0u);
  s.Dispatch(*bounds_, {BufferView(*L.seg_of), BufferView(pts_in), BufferView(*ws.bmin), BufferView(*ws.bmax)},
             BoundsPush{n}, groups, 1, 1, "voxel_bounds");
  const InsertPush push{n, inv_};
  s.Dispatch(*insert_,
             {BufferView(*L.segs), BufferView(*L.seg_of), BufferView(pts_in), BufferView(*ws.bmin), BufferView(*ws.bmax),
              BufferView(*ws.tkey), BufferView(*ws.tacc), BufferView(*ws.slot_of)},
             push, groups, 1, 1, "voxel_insert");
  if (chunk_count_) {
    if (L.chunks > ctx_->caps().max_workgroup_count[0]) return Fail("voxel_grid: too many chunks for one dispatch");
    POMONA_ASSIGN(std::shared_ptr<Buffer> chunk_count, Buffer::Create(ctx_, std::max(L.chunks, 1u) * 4ull));
    POMONA_ASSIGN(std::shared_ptr<Buffer> chunk_base, Buffer::Create(ctx_, std::max(L.chunks, 1u) * 4ull));
    s.Keep(chunk_count), s.Keep(chunk_base);
    s.Dispatch(*chunk_count_,
               {BufferView(*L.segs), BufferView(*L.chunk_seg), BufferView(pts_in), BufferView(*ws.bmin),
                BufferView(*ws.bmax), BufferView(*ws.tkey), BufferView(*ws.tacc), BufferView(*ws.slot_of),
                BufferView(*chunk_count)},
               ChunkCountPush{L.chunks, inv_}, L.chunks, 1, 1, "voxel_compact_count");
    s.Dispatch(*chunk_scan_, {BufferView(*L.segs), BufferView(*chunk_count), BufferView(*chunk_base), BufferView(counts)},
               ChunkScanPush{L.nsegs}, DispatchGroups(L.nsegs, 64), 1, 1, "voxel_compact_scan");
    s.Dispatch(*chunk_write_,
               {BufferView(*L.segs), BufferView(*L.chunk_seg), BufferView(pts_in), BufferView(*ws.bmin),
                BufferView(*ws.bmax), BufferView(*ws.tkey), BufferView(*ws.tacc), BufferView(*ws.slot_of),
                BufferView(*chunk_base), BufferView(pts_out)},
               ChunkWritePush{L.chunks, inv_, leaf_}, L.chunks, 1, 1, "voxel_compact_write");
    return {};
  }
  const CompactPush cpush{L.nsegs, inv_, leaf_};
  s.Dispatch(*compact_,
             {BufferView(*L.segs), BufferView(pts_in), BufferView(*ws.bmin), BufferView(*ws.bmax), BufferView(*ws.tkey),
              BufferView(*ws.tacc), BufferView(*ws.slot_of), BufferView(pts_out), BufferView(counts)},
             cpush, L.nsegs, 1, 1, "voxel_compact");
  return {};
}

std::vector<VoxelGrid::Voxel> VoxelGrid::Reference(const float* pts4, size_t n, float leaf, bool* overflow) {
  const float inv = 1.0f / leaf;
  float mn[3] = {std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                 std::numeric_limits<float>::max()};
  float mx[3] = {-mn[0], -mn[0], -mn[0]};
  size_t live = 0;
  for (size_t i = 0; i < n; ++i) {
    if (pts4[4 * i + 3] == 0.f) continue;
    ++live;
    for (int a = 0; a < 3; ++a) mn[a] = std::min(mn[a], pts4[4 * i + a]), mx[a] = std::max(mx[a], pts4[4 * i + a]);
  }
  std::vector<Voxel> out;
  if (overflow) *overflow = false;
  if (!live) return out;
  int64_t d[3];
  for (int a = 0; a < 3; ++a) d[a] = static_cast<int64_t>((mx[a] - mn[a]) * inv) + 1;
  if (d[0] * d[1] * d[2] > int64_t(std::numeric_limits<int32_t>::max())) {
    if (overflow) *overflow = true;
    for (size_t i = 0; i < n; ++i)
      if (pts4[4 * i + 3] != 0.f) out.push_back({0, {pts4[4 * i], pts4[4 * i + 1], pts4[4 * i + 2]}});
    return out;
  }
  int minb[3], maxb[3], divb[3];
  for (int a = 0; a < 3; ++a) {
    minb[a] = static_cast<int>(std::floor(mn[a] * inv));
    maxb[a] = static_cast<int>(std::floor(mx[a] * inv));
    divb[a] = maxb[a] - minb[a] + 1;
  }
  std::map<uint32_t, std::pair<std::array<double, 3>, int>> acc;
  for (size_t i = 0; i < n; ++i) {
    if (pts4[4 * i + 3] == 0.f) continue;
    uint32_t ijk[3];
    for (int a = 0; a < 3; ++a)
      ijk[a] = static_cast<uint32_t>(static_cast<int>(std::floor(pts4[4 * i + a] * inv) - static_cast<float>(minb[a])));
    const uint32_t idx = ijk[0] + ijk[1] * uint32_t(divb[0]) + ijk[2] * uint32_t(divb[0]) * uint32_t(divb[1]);
    auto& e = acc[idx];
    for (int a = 0; a < 3; ++a) e.first[a] += pts4[4 * i + a];
    ++e.second;
  }
  for (const auto& [idx, e] : acc)
    out.push_back({idx, {float(e.first[0] / e.second), float(e.first[1] / e.second), float(e.first[2] / e.second)}});
  return out;
}

}  // namespace pomona
