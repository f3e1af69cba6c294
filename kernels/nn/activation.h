// Activations fused into kernels (shader spec constant ACT uses the same numbering).
#pragma once
#include <cmath>

namespace pomona {

enum class Activation : unsigned { kNone = 0, kRelu = 1, kGelu = 2 };

inline float Activate(Activation a, float v) {
  switch (a) {
    case Activation::kRelu: return v > 0.f ? v : 0.f;
    case Activation::kGelu: {  // tanh approximation, as torch.nn.GELU(approximate="tanh")
      const float c = 0.7978845608028654f;
      return 0.5f * v * (1.f + std::tanh(c * (v + 0.044715f * v * v * v)));
    }
    default: return v;
  }
}

}  // namespace pomona
