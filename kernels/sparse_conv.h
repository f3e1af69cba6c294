// SparseConv: sparse 3-D convolution as gather-GEMM over a kernel map (KernelMap):
// out[o] = act(b + sum_k W_k^T x[nbr[o, k]]), W [KV, Cin, Cout] (MinkowskiEngine's layout),
// Cout a multiple of 4, for o < counts[out_slot] (device count, at most max_out, which sizes the
// buffers; the dispatches follow the count: kernels/row_grid.h).
// Two Vulkan schedules: fused (sparse_conv.comp: one dispatch, each invocation's rows through
// every offset any of them has) and offsets (sparse_conv_pairs.comp builds a pair list per
// offset, then one sparse_conv_offset.comp dispatch per offset computes only the present
// neighbours, the centre's last over every row with bias and activation: ~2.4x fewer products
// on fruitlet voxel shells, for KV + 1 dispatches and two fills).
#pragma once
#include "kernels/coord_hash.h"
#include "kernels/row_grid.h"

namespace pomona {

struct Bf16Weights;  // kernels/cpu/bf16_gemm.h

// Work per invocation: `rows` output rows x `groups` vec4 channel groups; `wg` invocations per
// workgroup; 0 = the device type's defaults (CPU drivers 8 rows x up to 4 groups, 64; GPUs 4 x up
// to 2, 128; see sparse_conv.cpp).
// offsets: 1 the offset schedule, 0 the fused one, -1 by device type and width (CPU drivers:
// offsets from 64 input channels, as BM_encoder/vulkan measures per layer on lavapipe; GPUs
// fused, one dispatch; tools/gpu-check.sh benches both).
struct SparseConvTile {
  uint32_t rows = 0, groups = 0, wg = 0;
  int offsets = -1;
};

class SparseConv {
 public:
  static Result<SparseConv> Create(std::shared_ptr<Context> ctx, uint32_t cin, uint32_t cout, uint32_t kv, bool relu,
                                   SparseConvTile tile = {});
  // W: kv*cin*cout floats, b: cout floats.
  Status SetWeights(const std::vector<float>& W, const std::vector<float>& b);
  Status Record(Stream& s, const Buffer& x, const Buffer& nbr, const Buffer& counts, uint32_t out_slot,
              uint64_t max_out, Buffer& out) const;
  uint32_t cin() const { return cin_; }
  uint32_t cout() const { return cout_; }
  uint32_t kv() const { return kv_; }

  static void Reference(const std::vector<float>& x, const std::vector<uint32_t>& nbr, uint64_t n_out,
                        const std::vector<float>& W, const std::vector<float>& b, uint32_t cin, uint32_t cout,
                        uint32_t kv, bool relu, std::vector<float>& out);

 private:
  void RecordNative(Stream& s, const Buffer& x, const Buffer& nbr, const Buffer& counts, uint32_t out_slot, uint64_t max_out, Buffer& out) const;
  Status RecordOffsets(Stream& s, const Buffer& x, const Buffer& nbr, const Buffer& counts, uint32_t out_slot,
                       uint64_t max_out, Buffer& out) const;
  void PackBf16(const std::vector<float>& W);  // kernels/cpu/sparse_conv.cpp
  // Native backend with Context::bf16(): each W_k packed once for the bf16 tiles.
  std::shared_ptr<std::vector<Bf16Weights>> w_bf16_;
  bool relu_ = false;
  std::string label_;  // sparse_conv_<cin>x<cout>k<kv>: per-layer timings
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_;  // fused, or the offset schedule's per-offset kernel
  std::shared_ptr<Kernel> pairs_kernel_;  // the offset schedule's pair lists
  bool offsets_ = false;
  // The offset schedule's pair lists [kv, max_out] and their counts [kv], grown as needed.
  mutable std::shared_ptr<Buffer> lists_, list_counts_;
  RowGrid grid_;  // the dispatches' sizes (Vulkan)
  // One invocation per RPT rows x GPT channel groups, wg_ to a workgroup.
  RowShape Shape() const { return {1, rpt_, cout_ / 4 / gpt_, wg_}; }
  std::shared_ptr<Buffer> w_, b_;
  uint32_t cin_ = 0, cout_ = 0, kv_ = 0, wg_ = 64, rpt_ = 8, gpt_ = 1;
};

}  // namespace pomona
