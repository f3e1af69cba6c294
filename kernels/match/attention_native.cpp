// Attention on the native CPU backend: one task per (pair, image, head); T is at most a few
// dozen tokens, so scores, softmax and the weighted sum stay in registers and L1.
#include <cmath>
#include <vector>

#include "kernels/match/attention.h"
#include "runtime/thread_pool.h"

namespace pomona {
namespace {

// out = sum_j s[j] * inv * v_j over T value rows (v + j * stride): for a head's usual width the
// sums stay in registers (the output rows may alias nothing the compiler can see, but it cannot
// tell), the rows added in the same order as the general loop adds them.
template <int DH>
void WeightedValues(const float* s, float inv, const float* v, uint64_t stride, uint32_t T, float* out) {
  float acc[DH] = {};
  for (uint32_t j = 0; j < T; ++j) {
    const float wj = s[j] * inv;
    const float* vj = v + j * stride;
    for (int c = 0; c < DH; ++c) acc[c] += wj * vj[c];
  }
  for (int c = 0; c < DH; ++c) out[c] = acc[c];
}

}  // namespace

void Attention::RecordNative(Stream& s, BufferView qkv, BufferView counts, BufferView out, uint32_t pairs,
                             uint32_t tokens) const {
  const float* Q = HostPtr<const float>(qkv);
  const uint32_t* Cn = HostPtr<const uint32_t>(counts);
  float* O = HostPtr<float>(out);
  const uint32_t D = D_, H = H_, T = tokens, dh = D_ / H_;
  const bool cross = cross_;
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    const float scale = 1.f / std::sqrt(float(dh));
    pool.ParallelFor(uint64_t{pairs} * 2 * H, 16, [&](uint64_t i0, uint64_t i1) {
      std::vector<float> sc(T);
      for (uint64_t i = i0; i < i1; ++i) {
        const uint32_t h = uint32_t(i % H), g = uint32_t(i / H % 2), p = uint32_t(i / (2 * H));
        const uint32_t kg = cross ? 1 - g : g, nk = Cn[p * 2 + kg];
        const float* kbase = Q + uint64_t(p * 2 + kg) * T * 3 * D;
        for (uint32_t t = 0; t < T; ++t) {
          const float* q = Q + (uint64_t(p * 2 + g) * T + t) * 3 * D + h * dh;
          // Four keys' dot products at a time: four independent chains of adds where one
          // chain waited on each add, each summed in the same order over c as alone.
          const float* k0 = kbase + D + h * dh;
          const uint64_t ks = uint64_t{3} * D;
          uint32_t j = 0;
          for (; j + 4 <= T; j += 4) {
            const float *ka = k0 + j * ks, *kb = ka + ks, *kc = kb + ks, *kd = kc + ks;
            float a0 = 0.f, a1 = 0.f, a2 = 0.f, a3 = 0.f;
            for (uint32_t c = 0; c < dh; ++c) {
              a0 += q[c] * ka[c];
              a1 += q[c] * kb[c];
              a2 += q[c] * kc[c];
              a3 += q[c] * kd[c];
            }
            sc[j] = a0, sc[j + 1] = a1, sc[j + 2] = a2, sc[j + 3] = a3;
          }
          for (; j < T; ++j) {
            const float* k = k0 + j * ks;
            float acc = 0.f;
            for (uint32_t c = 0; c < dh; ++c) acc += q[c] * k[c];
            sc[j] = acc;
          }
          float mx = -INFINITY;
          for (j = 0; j < T; ++j) {
            sc[j] = j < nk ? sc[j] * scale : -1.0e9f;  // the model's masked_fill
            mx = std::max(mx, sc[j]);
          }
          float sum = 0.f;
          for (uint32_t j = 0; j < T; ++j) sum += (sc[j] = std::exp(sc[j] - mx));
          const float inv = 1.f / sum;
          float* o = O + (uint64_t(p * 2 + g) * T + t) * D + h * dh;
          const float* v0 = kbase + 2 * D + h * dh;
          if (dh == 32) {
            WeightedValues<32>(sc.data(), inv, v0, ks, T, o);
          } else {
            for (uint32_t c = 0; c < dh; ++c) o[c] = 0.f;
            for (j = 0; j < T; ++j) {
              const float wj = sc[j] * inv;
              for (uint32_t c = 0; c < dh; ++c) o[c] += wj * v0[j * ks + c];
            }
          }
        }
      }
    });
  }, "attention");
}

}  // namespace pomona
