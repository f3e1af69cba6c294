// Linear: torch.nn.Linear on the device, y[M, out] = act(x W^T + b) as one Gemm.
#pragma once
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "kernels/nn/add.h"
#include "kernels/nn/gemm.h"
#include "runtime/tensor.h"
#include "runtime/weights.h"

namespace pomona {

class Linear {
 public:
  // `name`.weight [out, in] and `name`.bias [out]. `scale` multiplies the weight, which folds
  // a constant input scale (the positional encoder's pos_scale) into the layer. `bf16`: bf16
  // inputs with fp32 sums on a native bf16 context (GemmOptions::bf16).
  static Result<Linear> Load(std::shared_ptr<Context> ctx, const Weights& w, const std::string& name, uint32_t in,
                             uint32_t out, Activation act = Activation::kNone, float scale = 1.f, bool bf16 = false);
  // Linears of one input stacked along the output ({name, out} each, e.g. q | k | v): one gemm.
  static Result<Linear> LoadStacked(std::shared_ptr<Context> ctx, const Weights& w,
                                    const std::vector<std::pair<std::string, uint32_t>>& parts, uint32_t in);
  Status Record(Stream& s, BufferView x, BufferView y, uint64_t M) const;
  // y += this layer of x (a residual branch's output): in place on the native backend, else the
  // layer into `scratch` and `add`.
  Status RecordResidual(Stream& s, BufferView x, BufferView y, BufferView scratch, const Add& add, uint64_t M) const;
  uint32_t out() const { return gemm_.N(); }

 private:
  static Result<Linear> Make(std::shared_ptr<Context> ctx, const std::vector<float>& W, const std::vector<float>& b,
                             uint32_t in, uint32_t out, Activation act, bool bf16);
  Gemm gemm_;
  Tensor weight_, bias_;
};

}  // namespace pomona
