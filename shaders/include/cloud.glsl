// Shared layout of the cloud kernels (kernels/cloud/cloud_layout.h mirrors it): images, segments
// (one per fruitlet, holding `capacity` consecutive slots from `start`), and helpers.
#ifndef POMONA_CLOUD_GLSL
#define POMONA_CLOUD_GLSL

struct CloudImage {
  vec4 cam;     // fx, fy, cx, cy
  vec4 rig;     // baseline, doffs, zmax, unused
  uvec4 dims;   // width, packed rows' end, disparity offset (floats), packed rows' begin
  uvec4 segs;   // first segment, segment count, first slot, slot count
};

struct CloudSegment {
  uvec4 a;  // start, capacity, image, table offset
  uvec4 b;  // table size (power of two), mask id, first chunk, chunks (kCloudChunk slots each)
};

// Order-preserving map of floats onto uints (for atomicMin/atomicMax and radix selection).
uint float_order(float f) {
  uint b = floatBitsToUint(f);
  return (b & 0x80000000u) != 0u ? ~b : (b | 0x80000000u);
}
float float_unorder(uint u) {
  return uintBitsToFloat((u & 0x80000000u) != 0u ? (u & 0x7fffffffu) : ~u);
}

#endif
