#include "pipeline/matcher/transformer_layer.h"

namespace pomona {

Result<BlockActivations> BlockActivations::Create(std::shared_ptr<Context> ctx, uint64_t rows,
                                                  const MatcherConfig& cfg) {
  const uint64_t d = cfg.d_model;
  BlockActivations a;
  POMONA_ASSIGN(a.normed, Tensor::Create(ctx, DType::kF32, {rows, d}));
  POMONA_ASSIGN(a.qkv, Tensor::Create(ctx, DType::kF32, {rows, 3 * d}));
  POMONA_ASSIGN(a.attended, Tensor::Create(ctx, DType::kF32, {rows, d}));
  POMONA_ASSIGN(a.update, Tensor::Create(ctx, DType::kF32, {rows, d}));
  POMONA_ASSIGN(a.hidden, Tensor::Create(ctx, DType::kF32, {rows, cfg.ffn_mult * d}));
  return a;
}

Result<std::shared_ptr<const BlockKernels>> BlockKernels::Create(std::shared_ptr<Context> ctx,
                                                                 const MatcherConfig& cfg) {
  auto k = std::make_shared<BlockKernels>();
  POMONA_ASSIGN(k->norm, LayerNorm::Create(ctx, cfg.d_model, cfg.layernorm_eps));
  POMONA_ASSIGN(k->self_attention, Attention::Create(ctx, cfg.d_model, cfg.n_heads, cfg.max_tokens, false));
  POMONA_ASSIGN(k->cross_attention, Attention::Create(ctx, cfg.d_model, cfg.n_heads, cfg.max_tokens, true));
  POMONA_ASSIGN(k->add, Add::Create(ctx));
  return std::shared_ptr<const BlockKernels>(std::move(k));
}

Result<AttentionBlock> AttentionBlock::Load(std::shared_ptr<Context> ctx, const Weights& w, const std::string& prefix,
                                            const MatcherConfig& cfg, bool cross,
                                            std::shared_ptr<const BlockKernels> k) {
  const uint32_t d = cfg.d_model, hidden = cfg.ffn_mult * d;
  AttentionBlock b;
  b.k_ = std::move(k);
  b.cross_ = cross;
  b.d_ = d;
  auto vec = [&](const std::string& name, Tensor& t) -> Status {
    POMONA_ASSIGN(auto v, w.Get(prefix + name, {d}));
    POMONA_ASSIGN(t, Tensor::FromHost(ctx, v));
    return {};
  };
  POMONA_TRY(vec(".norm1.weight", b.norm1_weight_));
  POMONA_TRY(vec(".norm1.bias", b.norm1_bias_));
  POMONA_TRY(vec(".norm2.weight", b.norm2_weight_));
  POMONA_TRY(vec(".norm2.bias", b.norm2_bias_));
  const std::string a = prefix + ".attn";
  POMONA_ASSIGN(b.qkv_, Linear::LoadStacked(ctx, w, {{a + ".q", d}, {a + ".k", d}, {a + ".v", d}}, d));
  // The branch outputs (out, fc1, fc2) take bf16 products on a native bf16 context: 5/8 of the
  // block's GEMM work. q | k | v stays fp32: the attention's softmax exponentiates their errors,
  // and with them the golden pairs' log assignment moved 1.1e-3, past the 1e-3 limit (5.7e-4
  // without them).
  constexpr bool kBf16 = true;
  POMONA_ASSIGN(b.out_, Linear::Load(ctx, w, a + ".out", d, d, Activation::kNone, 1.f, kBf16));
  POMONA_ASSIGN(b.fc1_, Linear::Load(ctx, w, prefix + ".ffn.fc1", d, hidden, Activation::kGelu, 1.f, kBf16));
  POMONA_ASSIGN(b.fc2_, Linear::Load(ctx, w, prefix + ".ffn.fc2", hidden, d, Activation::kNone, 1.f, kBf16));
  return b;
}

Status AttentionBlock::Record(Stream& s, Tensor& x, BlockActivations& a, BufferView counts, uint32_t pairs,
                              uint32_t tokens, uint64_t M) const {
  const Attention& attention = cross_ ? k_->cross_attention : k_->self_attention;
  POMONA_TRY(k_->norm.Record(s, x, norm1_weight_, norm1_bias_, a.normed, M));
  POMONA_TRY(qkv_.Record(s, a.normed, a.qkv, M));
  POMONA_TRY(attention.Record(s, a.qkv, counts, a.attended, pairs, tokens));
  POMONA_TRY(out_.RecordResidual(s, a.attended, x, a.update, k_->add, M));
  POMONA_TRY(k_->norm.Record(s, x, norm2_weight_, norm2_bias_, a.normed, M));
  POMONA_TRY(fc1_.Record(s, a.normed, a.hidden, M));
  POMONA_TRY(fc2_.RecordResidual(s, a.hidden, x, a.update, k_->add, M));
  return {};
}

Result<TransformerLayer> TransformerLayer::Load(std::shared_ptr<Context> ctx, const Weights& w,
                                                const std::string& prefix, const MatcherConfig& cfg,
                                                std::shared_ptr<const BlockKernels> k) {
  TransformerLayer l;
  POMONA_ASSIGN(l.self_block_, AttentionBlock::Load(ctx, w, prefix + ".self_block", cfg, false, k));
  POMONA_ASSIGN(l.cross_block_, AttentionBlock::Load(ctx, w, prefix + ".cross_block", cfg, true, k));
  return l;
}

Status TransformerLayer::Record(Stream& s, Tensor& x, BlockActivations& a, BufferView counts, uint32_t pairs,
                                uint32_t tokens, uint64_t M) const {
  POMONA_TRY(self_block_.Record(s, x, a, counts, pairs, tokens, M));
  return cross_block_.Record(s, x, a, counts, pairs, tokens, M);
}

}  // namespace pomona
