// PositionalEncoder (paper Sec. III-C, model.py): p = fc2(ReLU(fc1(pos_scale * corners))) on the
// PCA box corners of each fruitlet (12 values, or 24 for pos_mode "box").
#pragma once
#include "pipeline/matcher/linear.h"
#include "pomona/matcher_config.h"
#include "runtime/context.h"
#include "runtime/stream.h"
#include "runtime/weights.h"

namespace pomona {

class PositionalEncoder {
 public:
  // positional_encoder.fc1 / .fc2; pos_scale is folded into fc1's weight.
  static Result<PositionalEncoder> Load(std::shared_ptr<Context> ctx, const Weights& w, const MatcherConfig& cfg);
  // corners [M, corner_values] -> p [M, d]; hidden: [M, d] scratch for fc1's output.
  Status Record(Stream& s, BufferView corners, BufferView hidden, BufferView p, uint64_t M) const;

 private:
  Linear fc1_, fc2_;
};

}  // namespace pomona
