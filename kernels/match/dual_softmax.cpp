#include "kernels/match/dual_softmax.h"

#include <algorithm>
#include <cmath>

namespace pomona {

namespace {
struct DsPush {
  uint32_t pairs;
  float log_threshold;
  uint32_t tokens;
  static constexpr const char* kFields = "pairs log_threshold tokens";
};
double LogSigmoid(double x) { return std::min(x, 0.0) - std::log1p(std::exp(-std::fabs(x))); }
}  // namespace

Result<DualSoftmax> DualSoftmax::Create(std::shared_ptr<Context> ctx, uint32_t D, uint32_t T) {
  DualSoftmax d;
  d.ctx_ = ctx;
  d.D_ = D;
  d.T_ = T;
  POMONA_ASSIGN(d.kernel_, Kernel::Create(ctx, KernelSpec::For<DsPush>("dual_softmax", 5, {d.wg_, D, T})));
  return d;
}

Status DualSoftmax::Record(Stream& s, BufferView f, BufferView counts, BufferView log_assign, BufferView matches,
                         BufferView scores, uint32_t pairs, float threshold, uint32_t tokens) const {
  if (tokens == 0) tokens = T_;
  if (tokens > T_) return Fail("dual_softmax: " + std::to_string(tokens) + " tokens per image, more than T = " + std::to_string(T_));
  if (s.native()) { RecordNative(s, f, counts, log_assign, matches, scores, pairs, threshold, tokens); return {}; }
  const DsPush push{pairs, static_cast<float>(std::log(double(threshold))), tokens};
  s.Dispatch(*kernel_, {f, counts, log_assign, matches, scores}, push, SplitGroups(pairs), "dual_softmax");
  return {};
}

void DualSoftmax::Reference(const std::vector<float>& f, const std::vector<uint32_t>& counts, uint32_t pairs,
                            uint32_t D, uint32_t T, float threshold, std::vector<float>& log_assign,
                            std::vector<int32_t>& matches, std::vector<float>& scores) {
  const uint32_t T1 = T + 1;
  log_assign.assign(uint64_t{pairs} * T1 * T1, 0.f);
  matches.assign(uint64_t{pairs} * 2 * T, -1);
  scores.assign(uint64_t{pairs} * T, 0.f);
  for (uint32_t p = 0; p < pairs; ++p)
    ReferencePair(f.data(), counts.data(), p, D, T, threshold, log_assign.data(), matches.data(), scores.data());
}

void DualSoftmax::ReferencePair(const float* f, const uint32_t* counts, uint32_t p, uint32_t D, uint32_t T,
                                float threshold, float* log_assign, int32_t* matches, float* scores) {
  const uint32_t T1 = T + 1, RS = D + 1;
  std::fill(log_assign + uint64_t(p) * T1 * T1, log_assign + uint64_t(p + 1) * T1 * T1, 0.f);
  std::fill(matches + uint64_t(p) * 2 * T, matches + uint64_t(p + 1) * 2 * T, -1);
  std::fill(scores + uint64_t(p) * T, scores + uint64_t(p + 1) * T, 0.f);
  std::vector<double> S(T * T), lp(T * T);
  {
    const uint32_t na = std::min(counts[p * 2], T), nb = std::min(counts[p * 2 + 1], T);
    const float* a = f + uint64_t(p * 2) * T * RS;
    const float* b = f + uint64_t(p * 2 + 1) * T * RS;
    for (uint32_t i = 0; i < T; ++i)
      for (uint32_t j = 0; j < T; ++j) {
        double acc = 0;
        for (uint32_t c = 0; c < D; ++c) acc += double(a[i * RS + c]) * b[j * RS + c];
        S[i * T + j] = acc / std::sqrt(double(D));
      }
    float* P = log_assign + uint64_t(p) * T1 * T1;
    for (uint32_t i = 0; i < na; ++i)
      for (uint32_t j = 0; j < nb; ++j) {
        double mr = -1e300, mc = -1e300, sr = 0, scn = 0;
        for (uint32_t k = 0; k < nb; ++k) mr = std::max(mr, S[i * T + k]);
        for (uint32_t k = 0; k < nb; ++k) sr += std::exp(S[i * T + k] - mr);
        for (uint32_t k = 0; k < na; ++k) mc = std::max(mc, S[k * T + j]);
        for (uint32_t k = 0; k < na; ++k) scn += std::exp(S[k * T + j] - mc);
        const double v = (S[i * T + j] - mr - std::log(sr)) + (S[i * T + j] - mc - std::log(scn)) +
                         LogSigmoid(a[i * RS + D]) + LogSigmoid(b[j * RS + D]);
        lp[i * T + j] = v;
        P[i * T1 + j] = static_cast<float>(v);
      }
    for (uint32_t i = 0; i < na; ++i) P[i * T1 + T] = static_cast<float>(LogSigmoid(-a[i * RS + D]));
    for (uint32_t j = 0; j < nb; ++j) P[T * T1 + j] = static_cast<float>(LogSigmoid(-b[j * RS + D]));
    if (!na || !nb) return;
    std::vector<uint32_t> br(na), bc(nb);
    for (uint32_t i = 0; i < na; ++i) {
      uint32_t best = 0;
      for (uint32_t j = 1; j < nb; ++j)
        if (P[i * T1 + j] > P[i * T1 + best]) best = j;
      br[i] = best;
    }
    for (uint32_t j = 0; j < nb; ++j) {
      uint32_t best = 0;
      for (uint32_t i = 1; i < na; ++i)
        if (P[i * T1 + j] > P[best * T1 + j]) best = i;
      bc[j] = best;
    }
    for (uint32_t i = 0; i < na; ++i) {
      const uint32_t j = br[i];
      const double e = std::exp(double(P[i * T1 + j]));
      if (bc[j] == i && e > threshold) {
        matches[uint64_t(p * 2) * T + i] = int32_t(j);
        matches[uint64_t(p * 2 + 1) * T + j] = int32_t(i);
        scores[uint64_t(p) * T + i] = static_cast<float>(e);
      }
    }
  }
}

}  // namespace pomona
