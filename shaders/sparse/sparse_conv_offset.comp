#version 450
#extension GL_GOOGLE_include_directive : require
// One kernel offset of a sparse convolution over its pair list, x and W read through uniform
// texel buffers (see shaders/include/sparse_conv_offset.glsl and sparse_conv.comp for why).
#include "sparse_conv_offset.glsl"
