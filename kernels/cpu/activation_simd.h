// Activations over a whole row on the native CPU backend, written branch-free so the compiler
// vectorises them (std::tanh is a scalar libm call: ~13% of a batch run). GELU's tanh goes
// through exp: tanh(u) = 1 - 2 / (exp(2u) + 1), with exp by range reduction (x = n ln2 + r,
// |r| <= ln2/2) and a degree-6 polynomial for e^r (relative error ~2e-7); |error| of the
// activation is below 3e-7 * (1 + |v|) against the float reference.
#pragma once
#include <cstdint>
#include <cstring>

#include "kernels/nn/activation.h"

namespace pomona {

inline float ExpPoly(float x) {
  x = x < -87.f ? -87.f : (x > 88.f ? 88.f : x);
  const float n = __builtin_floorf(x * 1.44269504088896341f + 0.5f);
  const float r = x - n * 0.693145751953125f - n * 1.428606765330187045e-6f;  // ln2 split hi + lo
  float p = 1.f / 720.f;
  p = p * r + 1.f / 120.f;
  p = p * r + 1.f / 24.f;
  p = p * r + 1.f / 6.f;
  p = p * r + 0.5f;
  p = p * r + 1.f;
  p = p * r + 1.f;
  const int32_t bits = (int32_t(n) + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, 4);
  return p * scale;
}

inline void ActivateRow(Activation act, float* y, int64_t n) {
  if (act == Activation::kRelu) {
    for (int64_t i = 0; i < n; ++i) y[i] = y[i] > 0.f ? y[i] : 0.f;
  } else if (act == Activation::kGelu) {
    const float c = 0.7978845608028654f;
    for (int64_t i = 0; i < n; ++i) {
      const float v = y[i], u = c * (v + 0.044715f * v * v * v);
      const float t = 1.f - 2.f / (ExpPoly(2.f * u) + 1.f);
      y[i] = 0.5f * v * (1.f + t);
    }
  }
}

}  // namespace pomona
