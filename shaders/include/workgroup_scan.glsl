// An exclusive prefix sum over the workgroup's invocations: Hillis-Steele in shared memory,
// log2(workgroup size) rounds of two barriers, no subgroup size assumed. Every invocation of
// the workgroup calls it (it has barriers); it ends with a barrier, so it may be called again
// at once. Returns this invocation's prefix and, in `total`, the workgroup's sum. Include after
// common.glsl (the workgroup size).
#ifndef POMONA_WORKGROUP_SCAN_GLSL
#define POMONA_WORKGROUP_SCAN_GLSL

shared uint wg_scan[gl_WorkGroupSize.x];

uint workgroup_scan(uint v, out uint total) {
  const uint t = gl_LocalInvocationID.x;
  wg_scan[t] = v;
  barrier();
  for (uint off = 1u; off < gl_WorkGroupSize.x; off <<= 1u) {
    const uint add = t >= off ? wg_scan[t - off] : 0u;
    barrier();
    wg_scan[t] += add;
    barrier();
  }
  total = wg_scan[gl_WorkGroupSize.x - 1u];
  const uint incl = wg_scan[t];
  barrier();
  return incl - v;
}

#endif
