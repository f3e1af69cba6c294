#version 450
#extension GL_GOOGLE_include_directive : require
// sparse_conv_offset.comp with x and W read from storage buffers: for devices whose uniform
// texel buffers hold less than one storage binding (Context::texel_reads).
#define STORAGE_READS 1
#include "sparse_conv_offset.glsl"
