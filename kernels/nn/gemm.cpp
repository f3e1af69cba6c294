#include "kernels/nn/gemm.h"

#include <Eigen/Core>
#include <algorithm>
#include <numeric>

namespace pomona {

namespace {
struct GemmPush {
  uint32_t M, N, K;
  static constexpr const char* kFields = "M N K";
};
}  // namespace

Result<Gemm> Gemm::Create(std::shared_ptr<Context> ctx, uint32_t N, uint32_t K, GemmOptions o) {
  if (N == 0 || K == 0) return Fail("gemm: N and K must be positive");
  Gemm g;
  g.ctx_ = ctx;
  g.n_ = N;
  g.k_ = K;
  g.bias_ = o.bias;
  g.act_ = o.act;
  g.want_bf16_ = o.bf16 && ctx->native() && ctx->bf16() && K >= 32;
  // The device type's schedule (Context::gpu_schedule: a GPU-type device, or POMONA_SCHEDULE=gpu,
  // which runs the GPU schedules on lavapipe in CI).
  const bool cpu = !ctx->gpu_schedule();
  const bool texel = ctx->texel_reads(16);  // gemm.comp, or gemm_storage.comp where texel buffers are small
  const GemmSchedule sched = o.schedule;
  if (sched == GemmSchedule::kCoop) {
    // 64 x 64 tiles (shaders/nn/gemm_coop.comp): 20 KiB of shared memory, 128 invocations.
    if (ctx->native() || !ctx->caps().coop_matrix)
      return Fail("gemm: the coop schedule needs VK_NV_cooperative_matrix (16x16x16 fp16 into fp32), which " +
                  ctx->caps().name + " lacks");
    if (ctx->caps().shared_memory_bytes < 20480 || ctx->caps().max_workgroup_invocations < 128)
      return Fail("gemm: the coop schedule needs 20 KiB of shared memory and 128 invocations a workgroup");
    g.coop_ = true;
    g.wg_ = 128;
    g.bm_ = g.bn_ = 64;
    POMONA_ASSIGN(g.kernel_, Kernel::Create(ctx, KernelSpec::For<GemmPush>(
                                                     "gemm_coop", 4, {g.wg_, static_cast<uint32_t>(o.act), o.bias ? 1u : 0u})));
    return g;
  }
  g.outer_ = !ctx->native() && texel && K % 4 == 0 && N % 4 == 0 &&
             (sched == GemmSchedule::kOuter || (sched == GemmSchedule::kByDevice && cpu));
  g.tiled_ = !g.outer_ && (sched == GemmSchedule::kByDevice ? !cpu : sched == GemmSchedule::kTiled);
  if (g.outer_) {
    // 8 rows x up to 4 groups of 4 columns per invocation, 64 to a workgroup: the sparse
    // convolutions' tile on CPU drivers (kernels/sparse/sparse_conv.cpp).
    const uint32_t cg = N / 4;
    g.rm_ = o.rm ? o.rm : 8;
    g.rn_ = o.rn ? o.rn : (cg % 4 == 0 ? 4 : cg % 2 == 0 ? 2 : 1);
    g.wg_ = o.wg ? o.wg : 64;
    if (cg % g.rn_) return Fail("gemm: " + std::to_string(g.rn_) + " column groups do not divide N/4");
    g.bm_ = g.rm_;
  } else if (g.tiled_) {
    // 16x16 invocations, each a 4x4 register tile: a 64x64 output tile per workgroup.
    g.rm_ = o.rm ? o.rm : 4;
    g.rn_ = o.rn ? o.rn : 4;
    g.wg_ = o.wg ? o.wg : 256;
    const uint32_t tnt = 16, tmt = g.wg_ / tnt;
    g.bm_ = tmt * g.rm_;
    g.bn_ = tnt * g.rn_;
    if (g.wg_ % tnt) return Fail("gemm: tiled workgroup size must be a multiple of 16");
  } else {
    g.rm_ = o.rm ? o.rm : 8;
    g.rn_ = o.rn ? o.rn : 4;
    // Enough invocations to cover N in one workgroup row where possible, at least one SIMD width.
    g.wg_ = o.wg ? o.wg : std::clamp<uint32_t>((N + g.rn_ - 1) / g.rn_, 8, 64);
    g.bm_ = g.rm_;
    g.bn_ = g.wg_ * g.rn_;
  }
  if (g.wg_ > ctx->caps().max_workgroup_invocations) return Fail("gemm: workgroup too large for this device");
  if (g.outer_) {
    auto spec = KernelSpec::For<GemmPush>("gemm_outer", 6,
                                          {g.wg_, g.rm_, K, N, 1u, 0u, g.rn_, 1u, static_cast<uint32_t>(o.act),
                                           o.bias ? 1u : 0u});
    spec.WithTexel(0, VK_FORMAT_R32G32B32A32_SFLOAT).WithTexel(2, VK_FORMAT_R32G32B32A32_SFLOAT);
    POMONA_ASSIGN(g.kernel_, Kernel::Create(ctx, spec));
    return g;
  }
  const uint32_t bk = 16;
  const bool vec4 = K % 4 == 0;
  auto spec = KernelSpec::For<GemmPush>(texel ? "gemm" : "gemm_storage", 6,
                                        {g.wg_, g.rm_, g.rn_, static_cast<uint32_t>(o.act), o.bias ? 1u : 0u,
                                         vec4 ? 1u : 0u, g.tiled_ ? 1u : 0u, g.bm_, g.bn_, bk});
  if (texel) spec.WithTexel(1, VK_FORMAT_R32G32B32A32_SFLOAT).WithTexel(3, VK_FORMAT_R32G32B32A32_SFLOAT);
  POMONA_ASSIGN(g.kernel_, Kernel::Create(ctx, spec));
  return g;
}

std::vector<float> Gemm::Transposed(const std::vector<float>& W) const {
  std::vector<float> t(W.size());
  // 16 x 16 blocks: each block's reads and writes stay in a few cache lines (a 768 x 256
  // layer's column-order writes had missed on every store).
  constexpr uint32_t kB = 16;
  for (uint32_t n0 = 0; n0 < n_; n0 += kB)
    for (uint32_t k0 = 0; k0 < k_; k0 += kB)
      for (uint32_t n = n0; n < std::min(n_, n0 + kB); ++n)
        for (uint32_t k = k0; k < std::min(k_, k0 + kB); ++k) t[uint64_t{k} * n_ + n] = W[uint64_t{n} * k_ + k];
  return t;
}

std::vector<float> Gemm::PackWeights(const std::vector<float>& W) const {
  if (!outer_ || W.size() != uint64_t{n_} * k_) return W;
  return Transposed(W);
}

Status Gemm::Record(Stream& s, BufferView x, BufferView w, const BufferView* bias, BufferView y, uint64_t M) const {
  if (M == 0) return {};
  if (s.native()) { RecordNative(s, x, w, bias, y, M); return {}; }
  // Rows per dispatch: both X and Y chunks must fit one binding and start aligned, and the
  // workgroup count must stay within the device limit.
  const uint64_t align = std::max<uint64_t>({ctx_->caps().min_storage_buffer_offset_alignment,
                                             ctx_->caps().min_texel_buffer_offset_alignment, 4});
  const uint64_t range = ctx_->storage_range();
  uint64_t rows = std::min(range / (uint64_t{k_} * 4), range / (uint64_t{n_} * 4));
  rows = std::min<uint64_t>(rows, uint64_t{ctx_->caps().max_workgroup_count[0]} * bm_);
  // Alignment of chunk starts; whole tiles per chunk where a binding holds at least one.
  uint64_t step = 1;
  for (uint64_t bytes : {uint64_t{k_} * 4, uint64_t{n_} * 4}) {
    const uint64_t need = align / std::gcd(align, bytes);
    step = std::lcm(step, need);
  }
  if (rows >= std::lcm(step, uint64_t{bm_})) step = std::lcm(step, uint64_t{bm_});
  if (rows >= M) rows = M;
  else rows = std::max<uint64_t>(rows - rows % step, step);
  BufferView none = w;  // any valid buffer when there is no bias (never read)
  const BufferView& b = bias ? *bias : none;
  for (uint64_t m0 = 0; m0 < M; m0 += rows) {
    const uint64_t m = std::min(rows, M - m0);
    BufferView xc(*x.buffer, x.offset + m0 * k_ * 4, m * k_ * 4);
    BufferView yc(*y.buffer, y.offset + m0 * n_ * 4, m * n_ * 4);
    const GemmPush p{static_cast<uint32_t>(m), n_, k_};
    if (coop_) {
      s.Dispatch(*kernel_, {xc, w, b, yc}, p, static_cast<uint32_t>((m + bm_ - 1) / bm_), (n_ + bn_ - 1) / bn_, 1, "gemm_coop");
      continue;
    }
    if (outer_) {
      s.Dispatch(*kernel_, {xc, w, w, w, b, yc}, p, GridFor((m + rm_ - 1) / rm_ * (n_ / 4 / rn_), wg_), "gemm_outer");
      continue;
    }
    const auto gx = static_cast<uint32_t>((m + bm_ - 1) / bm_);
    const auto gy = (n_ + bn_ - 1) / bn_;
    // Bindings 1 and 3 are the vec4 (texel) views, read only when K % 4 == 0; otherwise any
    // whole buffer stands in (a texel view of fewer than 16 bytes may not fit its buffer).
    const bool vec4 = k_ % 4 == 0;
    const BufferView whole(*w.buffer);
    s.Dispatch(*kernel_, {xc, vec4 ? xc : whole, w, vec4 ? w : whole, b, yc}, p, gx, gy, 1, tiled_ ? "gemm_tiled" : "gemm");
  }
  return {};
}

void Gemm::Reference(const float* x, const float* w, const float* bias, float* y, uint64_t M, uint32_t N,
                     uint32_t K, Activation act) {
  using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::Map<const Mat> X(x, static_cast<Eigen::Index>(M), K);
  Eigen::Map<const Mat> W(w, N, K);
  Eigen::Map<Mat> Y(y, static_cast<Eigen::Index>(M), N);
  Y.noalias() = X * W.transpose();
  if (bias) Y.rowwise() += Eigen::Map<const Eigen::RowVectorXf>(bias, N);
  if (act != Activation::kNone)
    for (Eigen::Index i = 0; i < Y.size(); ++i) Y.data()[i] = Activate(act, Y.data()[i]);
}

}  // namespace pomona
