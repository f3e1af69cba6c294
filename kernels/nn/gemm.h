// Gemm: the linear layer Y[M,N] = act(X[M,K] W[N,K]^T + bias[N]) with W in PyTorch's
// [out, in] layout, for every row of a batch at once (tokens of many cluster pairs).
// The schedule follows the device: on CPU drivers the outer one (the sparse convolutions' register
// tile over W^T, where K and N are multiples of 4) or direct, shared-memory tiles on GPUs, and
// on request tensor cores (GemmSchedule::kCoop).
// Rows beyond one storage binding (maxStorageBufferRange) are split into several dispatches.
#pragma once
#include <memory>

#include "kernels/nn/activation.h"
#include "runtime/buffer.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"

namespace pomona {

// kByDevice: CPU drivers outer where K, N % 4 == 0 and texel reads, else direct; GPU-type devices
// (Context::gpu_schedule) tiled. kOuter falls back to direct where its shape or device does not
// allow it. kCoop (cooperative matrices: fp16 products, fp32 sums) only where
// Capabilities::coop_matrix, and only when asked for: its precision is not fp32's.
enum class GemmSchedule { kByDevice, kDirect, kTiled, kOuter, kCoop };

struct GemmOptions {
  Activation act = Activation::kNone;
  bool bias = true;
  GemmSchedule schedule = GemmSchedule::kByDevice;
  uint32_t wg = 0;       // 0: default per schedule
  uint32_t rm = 0, rn = 0;
  // The native backend with Context::bf16() takes bf16 inputs with fp32 sums (kernels/cpu/bf16_gemm.h)
  // for this layer, where K >= 32; every other backend and context stays fp32.
  bool bf16 = false;
};

struct Bf16Weights;  // kernels/cpu/bf16_gemm.h
struct Fp32Weights;  // kernels/cpu/fp32_gemm.h

class Gemm {
 public:
  static Result<Gemm> Create(std::shared_ptr<Context> ctx, uint32_t N, uint32_t K, GemmOptions opts = {});
  // W [N, K] (PyTorch's [out, in]) as this schedule reads it: itself, or W^T [K, N] for the
  // outer schedule. Upload this once and pass it to Record.
  std::vector<float> PackWeights(const std::vector<float>& W) const;
  // On the native backend: W [N, K] packed once for the register tiles, which Record then reads
  // instead of w (w need not hold W then: any buffer): bf16 ones with opts.bf16 on a bf16
  // context, else fp32 ones on AVX-512 (kernels/cpu/fp32_gemm.h; POMONA_GEMM=blas or eigen keeps
  // Sgemm's). Elsewhere nothing.
  void PackTiles(const std::vector<float>& W);
  bool bf16() const { return w_bf16_ != nullptr; }
  bool packed() const { return w_bf16_ != nullptr || w_fp32_ != nullptr; }
  // w: PackWeights(W) on the device; bias may be null when opts.bias is false.
  Status Record(Stream& s, BufferView x, BufferView w, const BufferView* bias, BufferView y, uint64_t M) const;
  // y += x W^T + bias (a residual connection; no activation): the native backend only, which adds
  // the products into y's rows where they are (elsewhere the caller records Record and an Add).
  Status RecordAdd(Stream& s, BufferView x, BufferView w, const BufferView* bias, BufferView y, uint64_t M) const;
  uint32_t N() const { return n_; }
  uint32_t K() const { return k_; }
  bool tiled() const { return tiled_; }
  bool outer() const { return outer_; }
  bool coop() const { return coop_; }

  static void Reference(const float* x, const float* w, const float* bias, float* y, uint64_t M, uint32_t N,
                        uint32_t K, Activation act);

 private:
  void RecordNative(Stream& s, BufferView x, BufferView w, const BufferView* bias, BufferView y, uint64_t M,
                    bool add = false) const;
  std::vector<float> Transposed(const std::vector<float>& W) const;  // [N, K] -> [K, N]
  Activation act_ = Activation::kNone;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_;
  uint32_t n_ = 0, k_ = 0, wg_ = 0, rm_ = 0, rn_ = 0, bm_ = 0, bn_ = 0;
  bool tiled_ = false, outer_ = false, coop_ = false, bias_ = true, want_bf16_ = false;
  std::shared_ptr<const Bf16Weights> w_bf16_;
  std::shared_ptr<const Fp32Weights> w_fp32_;
};

}  // namespace pomona
