#include "pipeline/matcher/match_assignment.h"

namespace pomona {

Result<MatchAssignment> MatchAssignment::Load(std::shared_ptr<Context> ctx, const Weights& w,
                                              const std::string& prefix, const MatcherConfig& cfg) {
  MatchAssignment m;
  const uint32_t d = cfg.d_model;
  POMONA_ASSIGN(m.proj_, Linear::LoadStacked(ctx, w, {{prefix + ".final_proj", d}, {prefix + ".matchability", 1}}, d));
  POMONA_ASSIGN(m.dual_softmax_, DualSoftmax::Create(ctx, d, cfg.max_tokens));
  m.threshold_ = cfg.threshold;
  return m;
}

Status MatchAssignment::Record(Stream& s, BufferView x, BufferView projected, BufferView counts,
                               BufferView log_assign, BufferView matches, BufferView scores, uint32_t pairs,
                               uint32_t tokens, uint64_t M) const {
  POMONA_TRY(proj_.Record(s, x, projected, M));
  POMONA_TRY(dual_softmax_.Record(s, projected, counts, log_assign, matches, scores, pairs, threshold_, tokens));
  return {};
}

}  // namespace pomona
