#version 450
#extension GL_GOOGLE_include_directive : require
// SparseConv's GPU schedule, x read 4 channels at a time (see shaders/include/sparse_conv_gather.glsl).
#include "sparse_conv_gather.glsl"
