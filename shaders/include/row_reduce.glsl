// Sums and maxima over one workgroup (a workgroup per row: layernorm, softmax on GPUs), by a tree
// in shared memory: no subgroup operations, so no subgroup size is assumed. The workgroup size
// is a power of two of at most 256 (the ops choose it); every invocation must call, in uniform
// control flow.
#ifndef POMONA_ROW_REDUCE_GLSL
#define POMONA_ROW_REDUCE_GLSL

shared float row_red[256];

float wg_reduce(float v, bool take_max) {
  const uint t = gl_LocalInvocationID.x;
  row_red[t] = v;
  barrier();
  for (uint s = gl_WorkGroupSize.x / 2u; s > 0u; s >>= 1u) {  // log2(workgroup size) steps
    if (t < s) row_red[t] = take_max ? max(row_red[t], row_red[t + s]) : row_red[t] + row_red[t + s];
    barrier();
  }
  const float r = row_red[0];
  barrier();  // row_red is free again for the next reduction
  return r;
}

#endif
