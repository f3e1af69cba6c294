#include "pipeline/matcher/linear.h"

namespace pomona {

Result<Linear> Linear::Make(std::shared_ptr<Context> ctx, const std::vector<float>& W, const std::vector<float>& b,
                            uint32_t in, uint32_t out, Activation act, bool bf16) {
  Linear l;
  POMONA_ASSIGN(l.gemm_, Gemm::Create(ctx, out, in, {.act = act, .bf16 = bf16}));
  l.gemm_.PackTiles(W);
  // In the layout the GEMM's schedule reads ([out, in], or [in, out] for the outer schedule);
  // a layer packed for the native register tiles reads only those, and keeps one float in its place.
  if (l.gemm_.packed()) {
    POMONA_ASSIGN(l.weight_, Tensor::FromHost(ctx, std::vector<float>{0.f}, {1}));
  } else {
    POMONA_ASSIGN(l.weight_, Tensor::FromHost(ctx, l.gemm_.PackWeights(W), {out, in}));
  }
  POMONA_ASSIGN(l.bias_, Tensor::FromHost(ctx, b, {out}));
  return l;
}

Result<Linear> Linear::Load(std::shared_ptr<Context> ctx, const Weights& w, const std::string& name, uint32_t in,
                            uint32_t out, Activation act, float scale, bool bf16) {
  POMONA_ASSIGN(auto W, w.Get(name + ".weight", {out, in}));
  POMONA_ASSIGN(auto b, w.Get(name + ".bias", {out}));
  if (scale != 1.f)
    for (auto& v : W) v *= scale;
  return Make(std::move(ctx), W, b, in, out, act, bf16);
}

Result<Linear> Linear::LoadStacked(std::shared_ptr<Context> ctx, const Weights& w,
                                   const std::vector<std::pair<std::string, uint32_t>>& parts, uint32_t in) {
  std::vector<float> W, B;
  uint32_t out = 0;
  for (const auto& [name, n] : parts) {
    POMONA_ASSIGN(auto wi, w.Get(name + ".weight", {n, in}));
    POMONA_ASSIGN(auto bi, w.Get(name + ".bias", {n}));
    W.insert(W.end(), wi.begin(), wi.end());
    B.insert(B.end(), bi.begin(), bi.end());
    out += n;
  }
  return Make(std::move(ctx), W, B, in, out, Activation::kNone, false);
}

Status Linear::Record(Stream& s, BufferView x, BufferView y, uint64_t M) const {
  const BufferView b = bias_;
  POMONA_TRY(gemm_.Record(s, x, weight_, &b, y, M));
  return {};
}

Status Linear::RecordResidual(Stream& s, BufferView x, BufferView y, BufferView scratch, const Add& add,
                              uint64_t M) const {
  const BufferView b = bias_;
  if (s.native()) return gemm_.RecordAdd(s, x, weight_, &b, y, M);
  POMONA_TRY(gemm_.Record(s, x, weight_, &b, scratch, M));
  return add.Record(s, y, scratch, y, M * out());
}

}  // namespace pomona
