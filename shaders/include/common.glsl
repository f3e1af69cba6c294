// Shared GLSL for every Pomona kernel.
// Conventions: constant_id 0 is the workgroup size (local_size_x_id = 0); per-invocation work
// ("elements per invocation") and shapes are further specialization constants; nothing assumes
// a subgroup size; every loop is bounded by a constant or a push-constant count.
#ifndef POMONA_COMMON_GLSL
#define POMONA_COMMON_GLSL

#extension GL_EXT_control_flow_attributes : enable

layout(local_size_x_id = 0, local_size_y = 1, local_size_z = 1) in;

// Index of element k (0..PER-1) handled by this invocation: adjacent invocations touch adjacent
// elements, so both SIMD CPUs (lavapipe) and GPUs see contiguous accesses.
uint strided_index(uint k, uint per) {
  return (gl_WorkGroupID.x * per + k) * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
}

// Finite, tested on the exponent bits: a driver may fold isnan/isinf away under finite-math
// assumptions, and the stereo inputs carry NaN/Inf for unknown pixels.
bool finite_bits(float v) { return (floatBitsToUint(v) & 0x7f800000u) != 0x7f800000u; }
bool valid_disparity(float v) { return finite_bits(v) && v > 0.0; }

// tanh approximation, as torch.nn.GELU(approximate="tanh"). The argument is clamped to +-10:
// drivers that build tanh from exponentials give inf / inf = NaN past |u| ~ 44, and for |u| > 9.1
// tanh(u) is +-1 in fp32 anyway, so the clamp changes no result.
float gelu(float x) {
  const float c = 0.7978845608028654;  // sqrt(2/pi)
  return 0.5 * x * (1.0 + tanh(clamp(c * (x + 0.044715 * x * x * x), -10.0, 10.0)));
}

#endif
