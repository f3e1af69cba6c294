#version 450
#extension GL_GOOGLE_include_directive : require
// SparseConv's GPU schedule for a CIN that is no multiple of 4 (the stem's one channel): x read
// one channel at a time (see shaders/include/sparse_conv_gather.glsl).
#define X1 1
#include "sparse_conv_gather.glsl"
