#include "pipeline/matcher/positional_encoder.h"

namespace pomona {

Result<PositionalEncoder> PositionalEncoder::Load(std::shared_ptr<Context> ctx, const Weights& w,
                                                  const MatcherConfig& cfg) {
  PositionalEncoder p;
  const uint32_t d = cfg.d_model;
  POMONA_ASSIGN(p.fc1_, Linear::Load(ctx, w, "positional_encoder.fc1", cfg.corner_values(), d, Activation::kRelu,
                                     cfg.pos_scale));
  POMONA_ASSIGN(p.fc2_, Linear::Load(ctx, w, "positional_encoder.fc2", d, d));
  return p;
}

Status PositionalEncoder::Record(Stream& s, BufferView corners, BufferView hidden, BufferView p, uint64_t M) const {
  POMONA_TRY(fc1_.Record(s, corners, hidden, M));
  return fc2_.Record(s, hidden, p, M);
}

}  // namespace pomona
