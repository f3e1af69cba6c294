// SparseConv: sparse 3-D convolution as gather-GEMM over a kernel map (KernelMap):
// out[o] = act(b + sum_k W_k^T x[nbr[o, k]]), W [KV, Cin, Cout] (MinkowskiEngine's layout),
// Cout a multiple of 4, for o < counts[out_slot] (device count, at most max_out, which sizes the
// buffers; the dispatches follow the count: kernels/sparse/row_grid.h).
// Three Vulkan schedules (SparseConvSchedule):
//  - fused (sparse_conv.comp): one dispatch, each invocation's rows through every offset any of
//    them has, in registers (CPU drivers, narrow layers);
//  - offsets (sparse_conv_pairs.comp builds a pair list per offset, then one
//    sparse_conv_offset.comp dispatch per offset computes only the present neighbours, the
//    centre's last over every row with bias and activation: ~2.4x fewer products on fruitlet
//    voxel shells, for KV + 1 dispatches and one fill; CPU drivers from 64 input channels);
//  - gather, the GPU schedule (the same pair lists; sparse_conv_gather.comp: per offset a
//    shared-memory tiled GEMM over the gathered rows, then a scatter-add into the outputs).
#pragma once
#include "kernels/sparse/coord_hash.h"
#include "kernels/sparse/row_grid.h"

namespace pomona {

struct Bf16Weights;  // kernels/cpu/bf16_gemm.h
struct Fp32Weights;  // kernels/cpu/fp32_gemm.h

// kByDevice: CPU drivers fused below 64 input channels and offsets from there (as BM_encoder/vulkan
// measures per layer on lavapipe); GPU-type devices (Context::gpu_schedule) gather.
enum class SparseConvSchedule { kByDevice, kFused, kOffsets, kGather };
const char* ScheduleName(SparseConvSchedule s);  // "fused", "offsets", "gather"

// The fused and offset schedules' work per invocation: `rows` output rows x `groups` vec4 channel
// groups; `wg` invocations per workgroup; 0 = the defaults (8 rows x up to 4 groups, 64). The
// gather schedule's tile follows the layer's widths (sparse_conv.cpp).
struct SparseConvTile {
  uint32_t rows = 0, groups = 0, wg = 0;
  SparseConvSchedule schedule = SparseConvSchedule::kByDevice;
};

// Multiply-adds of one convolution over a kernel map: `useful` those of the present neighbours,
// `executed` what the chosen schedule computes (whole register tiles or workgroup tiles, and
// the centre's pass over every row).
struct SparseConvMacs {
  uint64_t useful = 0, executed = 0;
};

class SparseConv {
 public:
  static Result<SparseConv> Create(std::shared_ptr<Context> ctx, uint32_t cin, uint32_t cout, uint32_t kv, bool relu,
                                   SparseConvTile tile = {});
  // W: kv*cin*cout floats, b: cout floats.
  Status SetWeights(const std::vector<float>& W, const std::vector<float>& b);
  // x: the input level's features; nbr: the kernel map onto `level`, the output level (its
  // count and capacity size the work); out: level.capacity rows of cout.
  Status Record(Stream& s, const Buffer& x, const Buffer& nbr, const SparseLevel& level, Buffer& out) const;
  uint32_t cin() const { return cin_; }
  uint32_t cout() const { return cout_; }
  uint32_t kv() const { return kv_; }
  SparseConvSchedule schedule() const { return schedule_; }
  // The multiply-adds this op's schedule executes over the kernel map nbr [n_out, KV] (host copy).
  SparseConvMacs CountMacs(const std::vector<uint32_t>& nbr, uint64_t n_out) const;

  static void Reference(const std::vector<float>& x, const std::vector<uint32_t>& nbr, uint64_t n_out,
                        const std::vector<float>& W, const std::vector<float>& b, uint32_t cin, uint32_t cout,
                        uint32_t kv, bool relu, std::vector<float>& out);

 private:
  void RecordNative(Stream& s, const Buffer& x, const Buffer& nbr, const Buffer& counts, uint32_t out_slot, uint64_t max_out, Buffer& out) const;
  Status RecordOffsets(Stream& s, const Buffer& x, const Buffer& nbr, const Buffer& counts, uint32_t out_slot,
                       uint64_t max_out, Buffer& out) const;
  void PackTiles(const std::vector<float>& W);  // kernels/sparse/sparse_conv_native.cpp
  // Native backend: each W_k packed once for the register tiles, bf16 ones with Context::bf16()
  // from 32 input channels, else fp32 ones on AVX-512 (kernels/cpu/fp32_gemm.h).
  std::shared_ptr<std::vector<Bf16Weights>> w_bf16_;
  std::shared_ptr<std::vector<Fp32Weights>> w_fp32_;
  bool relu_ = false;
  std::string label_;  // sparse_conv_<cin>x<cout>k<kv>: per-layer timings
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_;  // fused, or the offset or gather schedule's per-offset kernel
  std::shared_ptr<Kernel> pairs_kernel_;  // the pair lists (offsets, gather)
  // The offset and gather schedules' pair lists [kv, max_out] and their counts [kv], grown as needed.
  mutable std::shared_ptr<Buffer> lists_, list_counts_;
  // The offset and gather schedules' accumulators besides out: the offsets take turns over up to
  // kOffsetSlabs of them (out included), so that the stream needs a barrier only once a round.
  static constexpr uint32_t kOffsetSlabs = 3;
  mutable std::shared_ptr<Buffer> partials_[kOffsetSlabs - 1];
  RowGrid grid_;  // the dispatches' sizes (Vulkan)
  // Fused and offsets: one invocation per RPT rows x GPT channel groups, wg_ to a workgroup.
  // Gather: one workgroup per BM list entries x BN output channels.
  RowShape Shape() const {
    return schedule_ == SparseConvSchedule::kGather ? RowShape{1, bm_, cout_ / bn_, 1} : RowShape{1, rpt_, cout_ / 4 / gpt_, wg_};
  }
  std::shared_ptr<Buffer> w_, b_;
  SparseConvSchedule schedule_ = SparseConvSchedule::kFused;
  uint32_t cin_ = 0, cout_ = 0, kv_ = 0, wg_ = 64, rpt_ = 8, gpt_ = 1;
  uint32_t bm_ = 32, bn_ = 16, rm_ = 1, bk_ = 16;  // the gather schedule's tile
  uint32_t pairs_wg_ = 64;                           // the pair lists' workgroup
};

}  // namespace pomona
