// DualSoftmax: the final assignment of the matcher on the device, one workgroup per pair:
// score matrix, log dual-softmax with matchability and dustbins ([pairs, T+1, T+1], invalid
// entries 0, as the PyTorch model's MatchAssignment), then mutual argmax over the valid block
// (first index on ties) with exp(P_ij) > threshold. Input rows (p*2 + image)*T + t: the final
// projection (D floats) then the matchability logit (row stride D + 1: one gemm of the
// concatenated [final_proj; matchability] weights).
#pragma once
#include <memory>
#include <vector>

#include "runtime/buffer.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"

namespace pomona {

class DualSoftmax {
 public:
  static Result<DualSoftmax> Create(std::shared_ptr<Context> ctx, uint32_t D, uint32_t T);
  // With N = tokens (the rows per image in f, at most T; 0 = T): log_assign: pairs*(N+1)^2
  // floats; matches: pairs*2*N int32 (A's partner in B, then B's in A, -1 = none); scores:
  // pairs*N floats (exp(P) of A's match, 0 if none).
  Status Record(Stream& s, BufferView f, BufferView counts, BufferView log_assign, BufferView matches,
              BufferView scores, uint32_t pairs, float threshold, uint32_t tokens = 0) const;
  static void Reference(const std::vector<float>& f, const std::vector<uint32_t>& counts, uint32_t pairs, uint32_t D,
                        uint32_t T, float threshold, std::vector<float>& log_assign, std::vector<int32_t>& matches,
                        std::vector<float>& scores);
  // One pair of the reference on raw arrays laid out as Record's (the native backend runs it).
  static void ReferencePair(const float* f, const uint32_t* counts, uint32_t p, uint32_t D, uint32_t T, float threshold,
                            float* log_assign, int32_t* matches, float* scores);

 private:
  void RecordNative(Stream& s, BufferView f, BufferView counts, BufferView log_assign, BufferView matches,
                    BufferView scores, uint32_t pairs, float threshold, uint32_t tokens) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_;
  uint32_t D_ = 0, T_ = 0, wg_ = 64;
};

}  // namespace pomona
