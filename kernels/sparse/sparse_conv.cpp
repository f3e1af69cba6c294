#include "kernels/sparse/sparse_conv.h"

#include <algorithm>

namespace pomona {

namespace {
struct SparseConvPush {
  uint32_t out_slot;
  static constexpr const char* kFields = "out_slot";
};
struct PairsPush {
  uint32_t out_slot, max_out, skip, slabs;
  static constexpr const char* kFields = "out_slot max_out skip slabs";
};
struct OffsetPush {
  uint32_t k, max_out, out_slot, final, slabs;
  static constexpr const char* kFields = "k max_out out_slot final slabs";
};
}  // namespace

const char* ScheduleName(SparseConvSchedule s) {
  switch (s) {
    case SparseConvSchedule::kFused: return "fused";
    case SparseConvSchedule::kOffsets: return "offsets";
    case SparseConvSchedule::kGather: return "gather";
    default: return "by_device";
  }
}

namespace {
// The largest of 64, 32, ... that divides v and is at most `most`.
uint32_t LargestDividing(uint32_t v, uint32_t most) {
  uint32_t d = most;
  while (d > 1 && v % d) d /= 2;
  return d;
}
}  // namespace

Result<SparseConv> SparseConv::Create(std::shared_ptr<Context> ctx, uint32_t cin, uint32_t cout, uint32_t kv,
                                      bool relu, SparseConvTile tile) {
  if (cout % 4) return Fail("sparse_conv: Cout " + std::to_string(cout) + " is not a multiple of 4");
  if (cin == 0 || kv == 0) return Fail("sparse_conv: Cin and KV must be positive");
  SparseConv c;
  c.ctx_ = ctx;
  c.cin_ = cin;
  c.cout_ = cout;
  c.kv_ = kv;
  c.relu_ = relu;
  const bool gpu = ctx->gpu_schedule();
  // By device type (Context::gpu_schedule). On CPU drivers the offsets win from 64 input channels
  // (BM_encoder/vulkan per layer on real fruitlet clouds: 1.5-2.3x); below, the lists and the
  // read-modify-writes cost more than the skipped products. GPUs gather.
  c.schedule_ = tile.schedule != SparseConvSchedule::kByDevice ? tile.schedule
                : gpu                                          ? SparseConvSchedule::kGather
                : cin >= 64                                    ? SparseConvSchedule::kOffsets
                                                               : SparseConvSchedule::kFused;
  c.label_ = std::string("sparse_conv_") + (c.schedule_ == SparseConvSchedule::kGather ? "gather_" : "") +
             std::to_string(cin) + "x" + std::to_string(cout) + "k" + std::to_string(kv);
  const uint32_t wg_limit = ctx->caps().max_workgroup_invocations ? ctx->caps().max_workgroup_invocations : 64;
  const uint32_t x4 = cin % 4 == 0;  // the shaders read 4 input channels at once
  const bool lists = c.schedule_ != SparseConvSchedule::kFused;
  if (c.schedule_ == SparseConvSchedule::kGather) {
    // Tiles of 32 list entries (a list's last tile is part-empty: 32 keeps that under a few per
    // cent of an encoder chunk's lists) x up to 64 output channels, 16-channel slabs; RM rows per
    // invocation so that a workgroup has 128 invocations where the tile allows (within the limit).
    c.bm_ = 32;
    c.bn_ = LargestDividing(cout, 64);
    if (c.bn_ % 4) c.bn_ = 4;
    c.bk_ = LargestDividing(cin, 16);
    const uint32_t tn = c.bn_ / 4;
    c.rm_ = std::max(1u, c.bm_ * tn / 128);
    while (c.bm_ / c.rm_ * tn > wg_limit && c.rm_ < c.bm_) c.rm_ *= 2;
    c.wg_ = c.bm_ / c.rm_ * tn;
    if (c.wg_ > wg_limit) return Fail("sparse_conv: the gather tile needs more invocations than this device's workgroup");
    const std::vector<uint32_t> constants = {c.wg_, c.bm_, cin, cout, kv, relu ? 1u : 0u, c.bn_, c.rm_, c.bk_};
    POMONA_ASSIGN(c.kernel_, Kernel::Create(ctx, KernelSpec::For<OffsetPush>(x4 ? "sparse_conv_gather" : "sparse_conv_gather_x1",
                                                                            10, constants)));
  } else {
    // A CPU driver runs a workgroup as one thread's SIMD lanes and amortises each invocation
    // over 8 rows x 4 channel groups (BM_sparse_conv/vulkan's best on lavapipe).
    c.wg_ = std::min(tile.wg ? tile.wg : 64u, wg_limit);
    c.rpt_ = tile.rows ? tile.rows : 8;
    const uint32_t cg = cout / 4;
    c.gpt_ = tile.groups ? tile.groups : (cg % 4 == 0 ? 4 : cg % 2 == 0 ? 2 : 1);
    if (cg % c.gpt_) return Fail("sparse_conv: " + std::to_string(c.gpt_) + " channel groups do not divide Cout/4");
    const bool texel = ctx->texel_reads(x4 ? 16 : 4);
    // Both schedules' shaders share their constants (shaders/include/sparse_conv_tile.glsl).
    const std::vector<uint32_t> constants = {c.wg_, c.rpt_, cin, cout, kv, relu ? 1u : 0u, c.gpt_, x4};
    auto spec = lists ? KernelSpec::For<OffsetPush>(texel ? "sparse_conv_offset" : "sparse_conv_offset_storage", 10, constants)
                      : KernelSpec::For<SparseConvPush>(texel ? "sparse_conv" : "sparse_conv_storage", 6, constants);
    if (texel)
      spec.WithTexel(0, x4 ? VK_FORMAT_R32G32B32A32_SFLOAT : VK_FORMAT_R32_SFLOAT).WithTexel(2, VK_FORMAT_R32G32B32A32_SFLOAT);
    if (texel && lists)  // out, read and written, and the partial sums the last pass reads
      spec.WithStorageTexel(5, VK_FORMAT_R32G32B32A32_SFLOAT).WithStorageTexel(8, VK_FORMAT_R32G32B32A32_SFLOAT)
          .WithStorageTexel(9, VK_FORMAT_R32G32B32A32_SFLOAT);
    POMONA_ASSIGN(c.kernel_, Kernel::Create(ctx, spec));
  }
  // Grids sized by the device's row counts (kernels/sparse/row_grid.h): the fused one by the level's
  // rows; the pair lists by the rows x KV, each offset's pass by its list.
  if (!ctx->native()) {
    POMONA_ASSIGN(c.grid_, RowGrid::Create(ctx, lists ? kv + 1 : 1));
  }
  if (!lists) return c;
  c.pairs_wg_ = std::min(64u, wg_limit);
  POMONA_ASSIGN(c.pairs_kernel_, Kernel::Create(ctx, KernelSpec::For<PairsPush>("sparse_conv_pairs", 7, {c.pairs_wg_, kv, cout / 4})));
  return c;
}

Status SparseConv::SetWeights(const std::vector<float>& W, const std::vector<float>& b) {
  if (W.size() != uint64_t{kv_} * cin_ * cout_ || b.size() != cout_)
    return Fail("sparse_conv: weights of " + std::to_string(W.size()) + "/" + std::to_string(b.size()) +
                " floats for [" + std::to_string(kv_) + ", " + std::to_string(cin_) + ", " + std::to_string(cout_) + "]");
  if (ctx_->native()) PackTiles(W);
  // Packed for the register tiles, the native pass reads only those: one float stands in for W.
  if (w_bf16_ || w_fp32_) {
    POMONA_ASSIGN(w_, DeviceVector(ctx_, std::vector<float>{0.f}));
  } else {
    POMONA_ASSIGN(w_, DeviceVector(ctx_, W));
  }
  POMONA_ASSIGN(b_, DeviceVector(ctx_, b));
  return {};
}

Status SparseConv::Record(Stream& s, const Buffer& x, const Buffer& nbr, const SparseLevel& level, Buffer& out) const {
  if (!level.counts) return Fail(label_ + ": the output level needs counts");
  const Buffer& counts = *level.counts;
  const uint32_t out_slot = level.slot;
  const uint64_t max_out = level.capacity;
  if (s.native()) { RecordNative(s, x, nbr, counts, out_slot, max_out, out); return {}; }
  if (schedule_ != SparseConvSchedule::kFused) return RecordOffsets(s, x, nbr, counts, out_slot, max_out, out);
  POMONA_TRY(grid_.Record(s, counts, out_slot, max_out, Shape(), 0));
  s.DispatchIndirect(*kernel_, {x, nbr, *w_, *b_, out, counts}, SparseConvPush{out_slot}, grid_.args(), 0, label_.c_str());
  return {};
}

Status SparseConv::RecordOffsets(Stream& s, const Buffer& x, const Buffer& nbr, const Buffer& counts,
                                 uint32_t out_slot, uint64_t max_out, Buffer& out) const {
  if (max_out == 0) return {};
  if (max_out > UINT32_MAX / kv_) return Fail("sparse_conv: " + std::to_string(max_out) + " output rows overflow the pair lists");
  const uint64_t list_bytes = max_out * kv_ * 4;
  if (!lists_ || lists_->bytes() < list_bytes) {
    if (lists_) s.Keep(lists_);  // commands recorded before still read the old lists
    POMONA_ASSIGN(lists_, Buffer::Create(ctx_, list_bytes));
  }
  if (!list_counts_) {
    POMONA_ASSIGN(list_counts_, Buffer::Create(ctx_, std::max<uint64_t>(kv_, 4) * 4));
  }
  // The pair lists, and out and the partial sums zero below the row count (sparse_conv_pairs.comp);
  // every offset but the centre over its list, taking turns over those accumulators (consecutive
  // offsets touch different buffers, so the stream puts one barrier before each round of them
  // instead of one before each offset); then the centre over every row, adding the partials, the
  // bias and the activation (sparse_conv_offset.glsl). The centre's "list length" is the row
  // count (the pairs pass writes it), so one RowGrid pass sizes all KV passes.
  const uint32_t n = uint32_t(max_out), centre = kv_ / 2;
  // Accumulators by schedule: on a GPU each barrier drains the device, and three cut a
  // convolution's barriers from KV to about KV / 3; a CPU driver runs the dispatches one after
  // another anyway, and each accumulator more is memory its caches must hold (lavapipe, a
  // 60-cluster batch: 2 cost ~3 % and 3 ~7 % of the wall time over 1).
  const uint32_t turns = schedule_ == SparseConvSchedule::kGather ? kOffsetSlabs : 2;
  const uint32_t slabs = std::min<uint32_t>(turns, std::max<uint32_t>(kv_ - 1, 1));
  const uint64_t out_bytes = max_out * cout_ * 4;
  for (uint32_t i = 0; i + 1 < slabs; ++i)
    if (!partials_[i] || partials_[i]->bytes() < out_bytes) {
      if (partials_[i]) s.Keep(partials_[i]);  // commands recorded before still use the old one
      POMONA_ASSIGN(partials_[i], Buffer::Create(ctx_, out_bytes));
    }
  Buffer* acc[kOffsetSlabs] = {&out, slabs > 1 ? partials_[0].get() : &out, slabs > 2 ? partials_[1].get() : &out};
  s.Fill(*list_counts_, 0);
  POMONA_TRY(grid_.Record(s, counts, out_slot, max_out, {kv_, 1, 1, pairs_wg_}, kv_));  // entry KV: the pairs pass
  s.DispatchIndirect(*pairs_kernel_, {nbr, counts, *lists_, *list_counts_, *acc[0], *acc[1], *acc[2]},
                     PairsPush{out_slot, n, centre, slabs}, grid_.args(), RowGrid::Offset(kv_), "sparse_conv_pairs");
  POMONA_TRY(grid_.Record(s, *list_counts_, 0, max_out, Shape(), 0, kv_));
  // Bindings 8 and 9 (the partials the centre's pass reads) hold the bias elsewhere: read-only,
  // never read there, so no other offset's pass waits on them.
  uint32_t turn = 0;
  for (uint32_t k = 0; k < kv_; ++k)
    if (k != centre) {
      Buffer& into = *acc[turn++ % slabs];
      s.DispatchIndirect(*kernel_, {x, nbr, *w_, *lists_, *list_counts_, into, counts, *b_, *b_, *b_},
                         OffsetPush{k, n, out_slot, 0, slabs}, grid_.args(), RowGrid::Offset(k), label_.c_str());
    }
  const Buffer& q1 = slabs > 1 ? *acc[1] : *b_;
  const Buffer& q2 = slabs > 2 ? *acc[2] : *b_;
  s.DispatchIndirect(*kernel_, {x, nbr, *w_, *lists_, *list_counts_, out, counts, *b_, q1, q2},
                     OffsetPush{centre, n, out_slot, 1, slabs}, grid_.args(), RowGrid::Offset(centre), label_.c_str());
  return {};
}

SparseConvMacs SparseConv::CountMacs(const std::vector<uint32_t>& nbr, uint64_t n_out) const {
  SparseConvMacs m;
  const uint64_t per_row = uint64_t{cin_} * cout_;
  std::vector<uint64_t> present(kv_, 0);
  for (uint64_t o = 0; o < n_out; ++o)
    for (uint32_t k = 0; k < kv_; ++k) present[k] += nbr[o * kv_ + k] != kEmpty;
  for (uint64_t p : present) m.useful += p * per_row;
  auto whole = [](uint64_t rows, uint64_t tile) { return (rows + tile - 1) / tile * tile; };
  if (ctx_->native()) {
    m.executed = m.useful;  // row by row over the present neighbours (kernels/sparse/sparse_conv_native.cpp)
  } else if (schedule_ == SparseConvSchedule::kFused) {
    // Each invocation's RPT rows through every offset any of them has (sparse_conv.glsl).
    for (uint64_t r0 = 0; r0 < n_out; r0 += rpt_)
      for (uint32_t k = 0; k < kv_; ++k) {
        bool any = false;
        for (uint64_t r = r0; r < std::min(n_out, r0 + rpt_); ++r) any = any || nbr[r * kv_ + k] != kEmpty;
        if (any) m.executed += rpt_ * per_row;
      }
  } else {
    // Each list in whole tiles; the centre's pass over every row.
    const uint64_t tile = schedule_ == SparseConvSchedule::kGather ? bm_ : rpt_;
    for (uint32_t k = 0; k < kv_; ++k) m.executed += whole(k == kv_ / 2 ? n_out : present[k], tile) * per_row;
  }
  return m;
}

void SparseConv::Reference(const std::vector<float>& x, const std::vector<uint32_t>& nbr, uint64_t n_out,
                           const std::vector<float>& W, const std::vector<float>& b, uint32_t cin, uint32_t cout,
                           uint32_t kv, bool relu, std::vector<float>& out) {
  out.assign(n_out * cout, 0.f);
  std::vector<double> acc(cout);
  for (uint64_t o = 0; o < n_out; ++o) {
    for (uint32_t c = 0; c < cout; ++c) acc[c] = b[c];
    for (uint32_t k = 0; k < kv; ++k) {
      const uint32_t j = nbr[o * kv + k];
      if (j == kEmpty) continue;
      for (uint32_t ci = 0; ci < cin; ++ci) {
        const double xv = x[uint64_t{j} * cin + ci];
        const float* w = &W[(uint64_t{k} * cin + ci) * cout];
        for (uint32_t c = 0; c < cout; ++c) acc[c] += xv * w[c];
      }
    }
    for (uint32_t c = 0; c < cout; ++c) out[o * cout + c] = static_cast<float>(relu && acc[c] < 0 ? 0.0 : acc[c]);
  }
}

}  // namespace pomona
