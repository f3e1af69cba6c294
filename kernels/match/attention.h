// Attention: multi-head scaled dot-product attention with a fused softmax over the short token
// sequences of cluster pairs (T tokens per image, the first counts[p*2+g] valid), for a batch of
// pairs in one dispatch. qkv rows (p*2 + g)*T + t hold q | k | v (3*D floats, one gemm of the
// concatenated projections); out rows the same tokens (D floats, before the output projection).
// Self mode: an image attends to itself; cross mode: to the other image of its pair. Invalid
// keys score NEG = -1e9 (the PyTorch model's masked_fill), so a query with no valid key averages
// all T values uniformly, as there.
#pragma once
#include <memory>
#include <vector>

#include "runtime/buffer.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"

namespace pomona {

class Attention {
 public:
  static Result<Attention> Create(std::shared_ptr<Context> ctx, uint32_t D, uint32_t heads, uint32_t T, bool cross);
  // tokens: the rows per image in qkv and out (at most T; 0 = T): a batch of small clusters is
  // laid out (p*2 + g)*tokens + t, not padded to the model's T.
  Status Record(Stream& s, BufferView qkv, BufferView counts, BufferView out, uint32_t pairs, uint32_t tokens = 0) const;
  static void Reference(const std::vector<float>& qkv, const std::vector<uint32_t>& counts, uint32_t pairs, uint32_t D,
                        uint32_t heads, uint32_t T, bool cross, std::vector<float>& out);

 private:
  void RecordNative(Stream& s, BufferView qkv, BufferView counts, BufferView out, uint32_t pairs, uint32_t tokens) const;
  bool cross_ = false;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_;
  uint32_t D_ = 0, H_ = 0, T_ = 0, wg_ = 64;
};

}  // namespace pomona
