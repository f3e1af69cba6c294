#version 450
#extension GL_GOOGLE_include_directive : require
// Linear layer / GEMM: Y[M,N] = act(X[M,K] * W[N,K]^T + bias[N]), W in PyTorch's [out, in]
// layout. Two schedules, chosen per device by specialization constant:
//  - direct (TILED = false, for CPU drivers such as lavapipe): every invocation of a workgroup
//    shares the same RM rows, so X loads are uniform (one scalar load broadcast to all SIMD
//    lanes); each invocation owns RN columns strided by the workgroup size; K is walked in
//    vec4 steps when K % 4 == 0, through uniform texel buffers (x4, w4): lavapipe (Mesa 22)
//    loads a storage buffer with a branch and a scalar load per lane and component, a texel
//    in one fetch per lane (the transformer of `pomona batch` 2x faster). Caches stand in for
//    shared memory on a CPU.
//  - tiled (TILED = true, the GPU schedule): a BM x BN output tile per workgroup, BK-deep slabs
//    of X and W staged through shared memory (rows padded against bank conflicts, read from
//    memory 16 bytes at a time where K % 4 == 0), an RM x RN register tile per invocation.
#include "gemm.glsl"
