#version 450
#extension GL_GOOGLE_include_directive : require
// Sparse convolution as gather-GEMM: out[o] = act(b + sum_k W_k^T x[nbr[o, k]]) for
// o < counts[out_slot]; W is [KV, CIN, COUT] (COUT a multiple of 4), missing neighbours
// (EMPTY) contribute nothing. Each invocation computes RPT consecutive rows x GPT groups of 4
// channels: every gathered x value feeds GPT vec4 FMAs and every weight vec4 RPT of them
// (gathers are the cost on CPU drivers). x and W are read through uniform texel buffers:
// lavapipe (Mesa 22) loads a storage buffer from a varying address with a branch and a scalar
// load per lane and component, a texel in one fetch per lane. Where CIN % 4 == 0 a texel of x
// is 4 input channels; a missing neighbour is row 0 weighted 0 rather than a branch per row.
#include "sparse_conv.glsl"
