#version 450
#extension GL_GOOGLE_include_directive : require
// Multi-head attention with a fused softmax for short sequences (the tokens of one cluster),
// for a batch of P cluster pairs at once. Rows of qkv are tokens (p*2 + image)*N + t with the
// q | k | v projections side by side (3*D floats); N (push constant, at most T) is the batch's
// token count per image, so that a batch of small clusters is not padded to the model's T. Queries of an image attend to the keys of the
// same image (CROSS = 0) or of the other image (CROSS = 1); key t of image g is valid when
// t < counts[p*2 + g]; invalid keys get the score NEG as in the PyTorch model (all invalid:
// a uniform average). Head h uses channels [h*DH, (h+1)*DH). One invocation: one query of one
// head, all N keys in registers (T bounds the loops).
#include "common.glsl"

layout(constant_id = 1) const uint D = 256;
layout(constant_id = 2) const uint H = 8;
layout(constant_id = 3) const uint T = 12;
layout(constant_id = 4) const uint CROSS = 0;
const uint DH = D / H;
const uint DH4 = DH / 4u;
const float NEG = -1.0e9;

layout(std430, binding = 0) readonly buffer QKV { vec4 qkv[]; };
layout(std430, binding = 1) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 2) writeonly buffer Out { vec4 o[]; };
layout(push_constant) uniform P { uint pairs, tokens; } p;

void main() {
  const uint tid = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * gl_WorkGroupSize.x +
                   gl_LocalInvocationID.x;
  const uint N = min(p.tokens, T);
  const uint t = tid % N, h = (tid / N) % H, g = (tid / (N * H)) % 2u, pr = tid / (N * H * 2u);
  if (pr >= p.pairs) return;
  const uint kg = CROSS != 0u ? 1u - g : g;
  const uint nk = counts[pr * 2u + kg];
  const uint qrow = (pr * 2u + g) * N + t, krow0 = (pr * 2u + kg) * N;
  const uint stride = 3u * D / 4u;  // vec4 per row
  vec4 q[DH4];
  [[unroll]] for (uint c = 0; c < DH4; ++c) q[c] = qkv[qrow * stride + h * DH4 + c];
  const float scale = 1.0 / sqrt(float(DH));
  float s[T];
  float m = NEG;
  for (uint j = 0; j < T; ++j) {
    if (j >= N) break;
    float acc = 0.0;
    const uint kb = (krow0 + j) * stride + D / 4u + h * DH4;
    [[unroll]] for (uint c = 0; c < DH4; ++c) acc += dot(q[c], qkv[kb + c]);
    s[j] = j < nk ? acc * scale : NEG;
    m = max(m, s[j]);
  }
  float sum = 0.0;
  for (uint j = 0; j < T; ++j) {
    if (j >= N) break;
    s[j] = exp(s[j] - m);
    sum += s[j];
  }
  vec4 acc[DH4];
  [[unroll]] for (uint c = 0; c < DH4; ++c) acc[c] = vec4(0.0);
  for (uint j = 0; j < T; ++j) {
    if (j >= N) break;
    const float a = s[j] / sum;
    const uint vb = (krow0 + j) * stride + 2u * D / 4u + h * DH4;
    [[unroll]] for (uint c = 0; c < DH4; ++c) acc[c] += a * qkv[vb + c];
  }
  [[unroll]] for (uint c = 0; c < DH4; ++c) o[qrow * (D / 4u) + h * DH4 + c] = acc[c];
}
