#include "kernels/match/attention.h"

#include <algorithm>
#include <cmath>

namespace pomona {

namespace {
struct AttentionPush {
  uint32_t pairs, tokens;
  static constexpr const char* kFields = "pairs tokens";
};
}  // namespace

Result<Attention> Attention::Create(std::shared_ptr<Context> ctx, uint32_t D, uint32_t heads, uint32_t T, bool cross) {
  if (heads == 0 || D % heads || (D / heads) % 4)
    return Fail("attention: D=" + std::to_string(D) + " must split into heads of a multiple of 4 channels");
  Attention a;
  a.ctx_ = ctx;
  a.D_ = D;
  a.H_ = heads;
  a.T_ = T;
  a.cross_ = cross;
  POMONA_ASSIGN(a.kernel_, Kernel::Create(ctx, KernelSpec::For<AttentionPush>("attention", 3, {a.wg_, D, heads, T, cross ? 1u : 0u})));
  return a;
}

Status Attention::Record(Stream& s, BufferView qkv, BufferView counts, BufferView out, uint32_t pairs,
                         uint32_t tokens) const {
  if (tokens == 0) tokens = T_;
  if (tokens > T_) return Fail("attention: " + std::to_string(tokens) + " tokens per image, more than T = " + std::to_string(T_));
  if (s.native()) { RecordNative(s, qkv, counts, out, pairs, tokens); return {}; }
  const uint64_t threads = uint64_t{pairs} * 2 * H_ * tokens;
  s.Dispatch(*kernel_, {qkv, counts, out}, AttentionPush{pairs, tokens}, GridFor(threads, wg_), "attention");
  return {};
}

void Attention::Reference(const std::vector<float>& qkv, const std::vector<uint32_t>& counts, uint32_t pairs,
                          uint32_t D, uint32_t heads, uint32_t T, bool cross, std::vector<float>& out) {
  const uint32_t dh = D / heads;
  out.assign(uint64_t{pairs} * 2 * T * D, 0.f);
  const double scale = 1.0 / std::sqrt(double(dh));
  std::vector<double> sc(T);
  for (uint32_t p = 0; p < pairs; ++p)
    for (uint32_t g = 0; g < 2; ++g) {
      const uint32_t kg = cross ? 1 - g : g, nk = counts[p * 2 + kg];
      for (uint32_t t = 0; t < T; ++t)
        for (uint32_t h = 0; h < heads; ++h) {
          const float* q = &qkv[(uint64_t(p * 2 + g) * T + t) * 3 * D + h * dh];
          double mx = -1e300;
          for (uint32_t j = 0; j < T; ++j) {
            const float* k = &qkv[(uint64_t(p * 2 + kg) * T + j) * 3 * D + D + h * dh];
            double acc = 0;
            for (uint32_t c = 0; c < dh; ++c) acc += double(q[c]) * k[c];
            sc[j] = j < nk ? acc * scale : -1.0e9;
            mx = std::max(mx, sc[j]);
          }
          double sum = 0;
          for (uint32_t j = 0; j < T; ++j) sum += (sc[j] = std::exp(sc[j] - mx));
          float* o = &out[(uint64_t(p * 2 + g) * T + t) * D + h * dh];
          for (uint32_t c = 0; c < dh; ++c) {
            double acc = 0;
            for (uint32_t j = 0; j < T; ++j) acc += sc[j] / sum * qkv[(uint64_t(p * 2 + kg) * T + j) * 3 * D + 2 * D + h * dh + c];
            o[c] = static_cast<float>(acc);
          }
        }
    }
}

}  // namespace pomona
