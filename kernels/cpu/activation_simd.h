// Activations over a whole row on the native CPU backend, on GCC / clang vectors of 8 floats
// (std::tanh is a scalar libm call, ~13% of a batch run; and a plain loop with the clamps below
// stays scalar, because under the default -ftrapping-math GCC will not turn a float comparison
// into a select). GELU's tanh goes through exp: tanh(u) = 1 - 2 / (exp(2u) + 1), with exp by
// range reduction (x = n ln2 + r, |r| <= ln2/2) and a degree-6 polynomial for e^r (relative
// error ~2e-7); |error| of the activation is below 3e-7 * (1 + |v|) against the float reference.
#pragma once
#include <cstdint>
#include <cstring>

#include "kernels/nn/activation.h"

namespace pomona {

namespace simd {
typedef float F8 __attribute__((vector_size(32)));
typedef int32_t I8 __attribute__((vector_size(32)));

inline F8 Splat(float v) { return F8{} + v; }

inline F8 ExpPoly(F8 x) {
  x = x > Splat(-87.f) ? x : Splat(-87.f);
  x = x < Splat(88.f) ? x : Splat(88.f);
  // n = round(x / ln2): adding and taking away 1.5 * 2^23 rounds (|x / ln2| < 2^22 here).
  const F8 n = (x * 1.44269504088896341f + 12582912.f) - 12582912.f;
  const F8 r = x - n * 0.693145751953125f - n * 1.428606765330187045e-6f;  // ln2 split hi + lo
  F8 p = Splat(1.f / 720.f);
  p = p * r + 1.f / 120.f;
  p = p * r + 1.f / 24.f;
  p = p * r + 1.f / 6.f;
  p = p * r + 0.5f;
  p = p * r + 1.f;
  p = p * r + 1.f;
  const I8 bits = (__builtin_convertvector(n, I8) + 127) << 23;
  F8 scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

inline F8 Gelu(F8 v) {
  const F8 u = 0.7978845608028654f * (v + 0.044715f * v * v * v);
  const F8 t = 1.f - 2.f / (ExpPoly(2.f * u) + 1.f);
  return 0.5f * v * (1.f + t);
}

inline F8 Relu(F8 v) { return v > Splat(0.f) ? v : Splat(0.f); }
}  // namespace simd

// y[i] = act(y[i]) for i < n: whole vectors, then the tail through one zero-padded vector.
inline void ActivateRow(Activation act, float* y, int64_t n) {
  if (act == Activation::kNone) return;
  auto apply = [act](simd::F8 v) { return act == Activation::kGelu ? simd::Gelu(v) : simd::Relu(v); };
  int64_t i = 0;
  for (; i + 8 <= n; i += 8) {
    simd::F8 v;
    std::memcpy(&v, y + i, sizeof v);
    v = apply(v);
    std::memcpy(y + i, &v, sizeof v);
  }
  if (i < n) {
    simd::F8 v{};
    std::memcpy(&v, y + i, size_t(n - i) * 4);
    v = apply(v);
    std::memcpy(y + i, &v, size_t(n - i) * 4);
  }
}

}  // namespace pomona
