// Float reductions for the native backend's row ops (layer norm): 32 partial
// sums, which the compiler keeps in vector registers (4 x 8 lanes under AVX2), so that the adds
// pipeline instead of each waiting on the one before, as a plain loop's single sum makes them
// (a float sum is not reassociated without -ffast-math). The result differs from the plain
// loop's by summation order only.
#pragma once
#include <cstdint>

namespace pomona::cpu {

constexpr uint32_t kPartials = 32;

inline float Reduce(const float (&p)[kPartials]) {
  float s = 0.f;
  for (uint32_t l = 0; l < kPartials; ++l) s += p[l];
  return s;
}

// sum_i x[i]
inline float Sum(const float* x, uint32_t n) {
  float p[kPartials] = {};
  uint32_t i = 0;
  for (; i + kPartials <= n; i += kPartials)
    for (uint32_t l = 0; l < kPartials; ++l) p[l] += x[i + l];
  for (; i < n; ++i) p[i % kPartials] += x[i];
  return Reduce(p);
}

// sum_i (x[i] - c)^2
inline float SumSquaresAbout(const float* x, float c, uint32_t n) {
  float p[kPartials] = {};
  uint32_t i = 0;
  for (; i + kPartials <= n; i += kPartials)
    for (uint32_t l = 0; l < kPartials; ++l) p[l] += (x[i + l] - c) * (x[i + l] - c);
  for (; i < n; ++i) p[i % kPartials] += (x[i] - c) * (x[i] - c);
  return Reduce(p);
}

}  // namespace pomona::cpu
