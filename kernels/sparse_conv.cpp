#include "kernels/sparse_conv.h"

#include <algorithm>

namespace pomona {

namespace {
struct SparseConvPush {
  uint32_t out_slot;
  static constexpr const char* kFields = "out_slot";
};
struct PairsPush {
  uint32_t out_slot, max_out, skip;
  static constexpr const char* kFields = "out_slot max_out skip";
};
struct OffsetPush {
  uint32_t k, max_out, out_slot, final;
  static constexpr const char* kFields = "k max_out out_slot final";
};
}  // namespace

Result<SparseConv> SparseConv::Create(std::shared_ptr<Context> ctx, uint32_t cin, uint32_t cout, uint32_t kv,
                                      bool relu, SparseConvTile tile) {
  if (cout % 4) return Fail("sparse_conv: Cout " + std::to_string(cout) + " is not a multiple of 4");
  SparseConv c;
  c.ctx_ = ctx;
  c.cin_ = cin;
  c.cout_ = cout;
  c.kv_ = kv;
  // By device type (Context::gpu_schedule): a CPU driver runs a workgroup as one thread's SIMD
  // lanes and amortises each invocation over 8 rows x 4 channel groups (BM_sparse_conv/vulkan's
  // best on lavapipe); a GPU wants many light invocations to hide latency: 4 rows x 2 groups,
  // 128 per workgroup (within the device's limit). tools/gpu-check.sh benches the alternatives.
  const bool gpu = ctx->gpu_schedule();
  const uint32_t wg_limit = ctx->caps().max_workgroup_invocations ? ctx->caps().max_workgroup_invocations : 64;
  c.wg_ = tile.wg ? tile.wg : gpu ? std::min(128u, wg_limit) : 64;
  c.relu_ = relu;
  c.label_ = "sparse_conv_" + std::to_string(cin) + "x" + std::to_string(cout) + "k" + std::to_string(kv);
  c.rpt_ = tile.rows ? tile.rows : gpu ? 4 : 8;
  const uint32_t cg = cout / 4, most = gpu ? 2 : 4;
  c.gpt_ = tile.groups ? tile.groups : (cg % most == 0 ? most : cg % 2 == 0 ? 2 : 1);
  const uint32_t x4 = cin % 4 == 0;  // the shader reads 4 input channels at once
  if (cg % c.gpt_) return Fail("sparse_conv: " + std::to_string(c.gpt_) + " channel groups do not divide Cout/4");
  const bool texel = ctx->texel_reads(x4 ? 16 : 4);
  // On CPU drivers the offsets win from 64 input channels (BM_encoder/vulkan per layer on real
  // fruitlet clouds: 1.5-2.3x); below, the lists and the read-modify-writes cost more than the
  // skipped products.
  c.offsets_ = tile.offsets >= 0 ? tile.offsets == 1 : !gpu && cin >= 64;
  // Both schedules' shaders share their constants (shaders/include/sparse_conv_tile.glsl).
  const std::vector<uint32_t> constants = {c.wg_, c.rpt_, cin, cout, kv, relu ? 1u : 0u, c.gpt_, x4};
  auto spec = c.offsets_ ? KernelSpec::For<OffsetPush>(texel ? "sparse_conv_offset" : "sparse_conv_offset_storage", 8, constants)
                         : KernelSpec::For<SparseConvPush>(texel ? "sparse_conv" : "sparse_conv_storage", 6, constants);
  if (texel)
    spec.WithTexel(0, x4 ? VK_FORMAT_R32G32B32A32_SFLOAT : VK_FORMAT_R32_SFLOAT).WithTexel(2, VK_FORMAT_R32G32B32A32_SFLOAT);
  if (texel && c.offsets_) spec.WithStorageTexel(5, VK_FORMAT_R32G32B32A32_SFLOAT);  // out, read and written
  POMONA_ASSIGN(c.kernel_, Kernel::Create(ctx, spec));
  // Grids sized by the device's row counts (kernels/row_grid.h): the fused one by the level's
  // rows; the offset schedule's pair lists by the rows x KV, each offset's pass by its list.
  if (!ctx->native()) {
    POMONA_ASSIGN(c.grid_, RowGrid::Create(ctx, c.offsets_ ? kv + 1 : 1));
  }
  if (!c.offsets_) return c;
  POMONA_ASSIGN(c.pairs_kernel_, Kernel::Create(ctx, KernelSpec::For<PairsPush>("sparse_conv_pairs", 4, {c.wg_, kv})));
  return c;
}

Status SparseConv::SetWeights(const std::vector<float>& W, const std::vector<float>& b) {
  if (W.size() != uint64_t{kv_} * cin_ * cout_ || b.size() != cout_)
    return Fail("sparse_conv: weights of " + std::to_string(W.size()) + "/" + std::to_string(b.size()) +
                " floats for [" + std::to_string(kv_) + ", " + std::to_string(cin_) + ", " + std::to_string(cout_) + "]");
  POMONA_ASSIGN(w_, DeviceVector(ctx_, W));
  POMONA_ASSIGN(b_, DeviceVector(ctx_, b));
  if (ctx_->native() && ctx_->bf16()) PackBf16(W);
  return {};
}

Status SparseConv::Record(Stream& s, const Buffer& x, const Buffer& nbr, const Buffer& counts, uint32_t out_slot,
                        uint64_t max_out, Buffer& out) const {
  if (s.native()) { RecordNative(s, x, nbr, counts, out_slot, max_out, out); return {}; }
  if (offsets_) return RecordOffsets(s, x, nbr, counts, out_slot, max_out, out);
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
  // out = 0; every offset but the centre over its list; then the centre over every row, with
  // the bias and the activation (sparse_conv_offset.glsl). The centre's "list length" is the
  // row count (sparse_conv_pairs.comp writes it), so one RowGrid pass sizes all KV passes.
  const uint32_t n = uint32_t(max_out), centre = kv_ / 2;
  s.Fill(out, 0, max_out * cout_ * 4);
  s.Fill(*list_counts_, 0);
  POMONA_TRY(grid_.Record(s, counts, out_slot, max_out, {kv_, 1, 1, wg_}, kv_));  // entry KV: the pairs pass
  s.DispatchIndirect(*pairs_kernel_, {nbr, counts, *lists_, *list_counts_}, PairsPush{out_slot, n, centre},
                     grid_.args(), RowGrid::Offset(kv_), "sparse_conv_pairs");
  POMONA_TRY(grid_.Record(s, *list_counts_, 0, max_out, Shape(), 0, kv_));
  for (uint32_t k = 0; k < kv_; ++k)
    if (k != centre)
      s.DispatchIndirect(*kernel_, {x, nbr, *w_, *lists_, *list_counts_, out, counts, *b_}, OffsetPush{k, n, out_slot, 0},
                         grid_.args(), RowGrid::Offset(k), label_.c_str());
  s.DispatchIndirect(*kernel_, {x, nbr, *w_, *lists_, *list_counts_, out, counts, *b_}, OffsetPush{centre, n, out_slot, 1},
                     grid_.args(), RowGrid::Offset(centre), label_.c_str());
  return {};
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
