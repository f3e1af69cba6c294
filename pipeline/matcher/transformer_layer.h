// TransformerLayer (paper Sec. III-D, model.py): a self-attention block (one set of weights for
// both images of a pair) then a cross-attention block, each pre-norm (model.py TransformerBlock):
//   x += out(attention(q|k|v(LN1(x))));  x += fc2(gelu(fc1(LN2(x))))
// over the tokens of a chunk of pairs, rows (pair * 2 + image) * T + t.
#pragma once
#include <memory>
#include <string>

#include "kernels/nn/add.h"
#include "kernels/match/attention.h"
#include "kernels/nn/layernorm.h"
#include "pipeline/matcher/linear.h"
#include "pomona/matcher_config.h"
#include "runtime/context.h"
#include "runtime/stream.h"
#include "runtime/weights.h"

namespace pomona {

// Scratch of the blocks, rows for the largest chunk (names as in TransformerBlock.forward).
struct BlockActivations {
  Tensor normed;    // LN(x)                              [rows, d]
  Tensor qkv;       // q | k | v                          [rows, 3d]
  Tensor attended;  // attention before the out gemm      [rows, d]
  Tensor update;    // the branch's output, added to x    [rows, d]
  Tensor hidden;    // ffn hidden layer                   [rows, ffn_mult * d]
  static Result<BlockActivations> Create(std::shared_ptr<Context> ctx, uint64_t rows, const MatcherConfig& cfg);
  // Rows [r0, r0 + n) of each: one chunk's share of a wave (batch_layout.h).
  BlockActivations Rows(uint64_t r0, uint64_t n) const {
    return {normed.Rows(r0, n), qkv.Rows(r0, n), attended.Rows(r0, n), update.Rows(r0, n), hidden.Rows(r0, n)};
  }
};

// The weightless kernels, shared by every block (one pipeline each).
struct BlockKernels {
  LayerNorm norm;
  Attention self_attention, cross_attention;
  Add add;
  static Result<std::shared_ptr<const BlockKernels>> Create(std::shared_ptr<Context> ctx, const MatcherConfig& cfg);
};

class AttentionBlock {
 public:
  // `prefix`: layers.<l>.self_block or .cross_block (norm1, attn.q|k|v|out, norm2, ffn.fc1|fc2).
  static Result<AttentionBlock> Load(std::shared_ptr<Context> ctx, const Weights& w, const std::string& prefix,
                                     const MatcherConfig& cfg, bool cross, std::shared_ptr<const BlockKernels> k);
  // x: [M, d] tokens of `pairs` pairs (M = pairs * 2 * tokens, tokens <= T), updated in place;
  // counts [pairs, 2].
  Status Record(Stream& s, Tensor& x, BlockActivations& a, BufferView counts, uint32_t pairs, uint32_t tokens,
                uint64_t M) const;

 private:
  std::shared_ptr<const BlockKernels> k_;
  bool cross_ = false;
  uint32_t d_ = 0;
  Tensor norm1_weight_, norm1_bias_, norm2_weight_, norm2_bias_;
  Linear qkv_, out_, fc1_, fc2_;
};

class TransformerLayer {
 public:
  // `prefix`: layers.<l>.
  static Result<TransformerLayer> Load(std::shared_ptr<Context> ctx, const Weights& w, const std::string& prefix,
                                       const MatcherConfig& cfg, std::shared_ptr<const BlockKernels> k);
  Status Record(Stream& s, Tensor& x, BlockActivations& a, BufferView counts, uint32_t pairs, uint32_t tokens,
                uint64_t M) const;
  // Each block alone: the self block reads only each image's own tokens.
  const AttentionBlock& self_block() const { return self_block_; }
  const AttentionBlock& cross_block() const { return cross_block_; }

 private:
  AttentionBlock self_block_, cross_block_;
};

}  // namespace pomona
