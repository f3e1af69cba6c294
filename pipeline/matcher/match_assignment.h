// MatchAssignment (paper Sec. III-E, model.py): [final_proj; matchability] of each token as one
// stacked gemm, then DualSoftmax: score matrix, log dual-softmax with matchability and dustbins,
// mutual argmax kept above the threshold. Only the last layer's head runs at inference.
#pragma once
#include <string>

#include "kernels/match/dual_softmax.h"
#include "pipeline/matcher/linear.h"
#include "pomona/matcher_config.h"
#include "runtime/context.h"
#include "runtime/stream.h"
#include "runtime/weights.h"

namespace pomona {

class MatchAssignment {
 public:
  // `prefix`: match_assignment.<l>.
  static Result<MatchAssignment> Load(std::shared_ptr<Context> ctx, const Weights& w, const std::string& prefix,
                                      const MatcherConfig& cfg);
  // x [M, d] (M = pairs * 2 * N, N = tokens per image, at most T) -> projected [M, d + 1]
  // (scratch) -> log_assign [pairs, (N+1)^2], matches [pairs, 2N], scores [pairs, N]; counts [pairs, 2].
  Status Record(Stream& s, BufferView x, BufferView projected, BufferView counts, BufferView log_assign,
                BufferView matches, BufferView scores, uint32_t pairs, uint32_t tokens, uint64_t M) const;

 private:
  Linear proj_;
  DualSoftmax dual_softmax_;
  float threshold_ = 0.1f;
};

}  // namespace pomona
