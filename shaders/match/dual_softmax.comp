#version 450
#extension GL_GOOGLE_include_directive : require
// Log assignment (LightGlue's dual-softmax with matchability) and the matches, one workgroup
// per cluster pair. f rows (p*2 + image)*N + t hold the final projection (D floats) followed by
// the matchability logit z (row stride D + 1). With na, nb valid tokens:
//   S_ij = <a_i, b_j> / sqrt(D),
//   P_ij = log_softmax_j(S)_ij + log_softmax_i(S)_ij + logsigmoid(zA_i) + logsigmoid(zB_j),
//   P_iT = logsigmoid(-zA_i), P_Tj = logsigmoid(-zB_j), every invalid entry 0;
// out: P as [pairs, N+1, N+1]. Matches: mutual argmax over the valid block (first index on
// ties) kept where P_ij > log(threshold): m[p*2*N + i] = j for image A and m[(p*2+1)*N + j] = i
// for image B (-1 otherwise); score[p*N + i] = exp(P_ij) (0 when unmatched). N (push constant,
// at most T, which sizes the shared arrays) is the batch's token count per image.
#include "common.glsl"

layout(constant_id = 1) const uint D = 256;
layout(constant_id = 2) const uint T = 12;
const float NEG = -1.0e9;

layout(std430, binding = 0) readonly buffer F { float f[]; };
layout(std430, binding = 1) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 2) writeonly buffer Out { float P[]; };
layout(std430, binding = 3) writeonly buffer Matches { int m[]; };
layout(std430, binding = 4) writeonly buffer Scores { float score[]; };
layout(push_constant) uniform Push { uint pairs; float log_threshold; uint tokens; } pc;

shared float S[T * T];
shared float LP[T * T];
shared float lse_r[T], lse_c[T], z[2u * T];
shared uint best_r[T], best_c[T];

float logsigmoid(float x) { return min(x, 0.0) - log(1.0 + exp(-abs(x))); }

void main() {
  const uint pr = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
  if (pr >= pc.pairs) return;  // uniform per workgroup
  const uint lid = gl_LocalInvocationID.x, W = gl_WorkGroupSize.x;
  const uint N = min(pc.tokens, T), N1 = N + 1u;
  const uint na = min(counts[pr * 2u], N), nb = min(counts[pr * 2u + 1u], N);
  const uint ra = pr * 2u * N, rb = (pr * 2u + 1u) * N, RS = D + 1u;
  const float scale = 1.0 / sqrt(float(D));
  for (uint e = lid; e < N * N; e += W) {
    const uint i = e / N, j = e % N;
    float acc = 0.0;
    for (uint c = 0; c < D; ++c) acc += f[(ra + i) * RS + c] * f[(rb + j) * RS + c];
    S[e] = acc * scale;
  }
  for (uint e = lid; e < 2u * N; e += W) z[e] = f[(ra + e) * RS + D];
  barrier();
  for (uint e = lid; e < 2u * N; e += W) {
    const uint r = e % N;
    const bool col = e >= N;
    float mx = NEG;
    for (uint k = 0; k < N; ++k) {
      const bool ok = col ? k < na : k < nb;
      mx = max(mx, ok ? (col ? S[k * N + r] : S[r * N + k]) : NEG);
    }
    float sum = 0.0;
    for (uint k = 0; k < N; ++k) {
      const bool ok = col ? k < na : k < nb;
      sum += exp((ok ? (col ? S[k * N + r] : S[r * N + k]) : NEG) - mx);
    }
    if (col) lse_c[r] = mx + log(sum); else lse_r[r] = mx + log(sum);
  }
  barrier();
  for (uint e = lid; e < N1 * N1; e += W) {
    const uint i = e / N1, j = e % N1;
    float v = 0.0;
    if (i < N && j < N) {
      const float s = S[i * N + j];
      v = (s - lse_r[i]) + (s - lse_c[j]) + logsigmoid(z[i]) + logsigmoid(z[N + j]);
      LP[i * N + j] = v;
      if (!(i < na && j < nb)) v = 0.0;
    } else if (i < N && j == N) {
      v = i < na ? logsigmoid(-z[i]) : 0.0;
    } else if (i == N && j < N) {
      v = j < nb ? logsigmoid(-z[N + j]) : 0.0;
    }
    P[pr * N1 * N1 + e] = v;
  }
  barrier();
  for (uint e = lid; e < 2u * N; e += W) {
    const uint r = e % N;
    const bool col = e >= N;
    uint best = 0u;
    float bv = 0.0;
    const uint n = col ? na : nb;
    for (uint k = 0; k < N; ++k) {
      if (k >= n) break;
      const float v = col ? LP[k * N + r] : LP[r * N + k];
      if (k == 0u || v > bv) { bv = v; best = k; }
    }
    if (col) best_c[r] = best; else best_r[r] = best;
  }
  barrier();
  for (uint e = lid; e < 2u * N; e += W) {
    const uint r = e % N;
    const bool col = e >= N;
    int match = -1;
    float sc = 0.0;
    if (!col && r < na && nb > 0u) {
      const uint j = best_r[r];
      const float v = LP[r * N + j];
      if (best_c[j] == r && v > pc.log_threshold) { match = int(j); sc = exp(v); }
    } else if (col && r < nb && na > 0u) {
      const uint i = best_c[r];
      if (best_r[i] == r && LP[i * N + r] > pc.log_threshold) match = int(i);
    }
    m[(pr * 2u + (col ? 1u : 0u)) * N + r] = match;
    if (!col) score[pr * N + r] = sc;
  }
}
