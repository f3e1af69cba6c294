#version 450
#extension GL_GOOGLE_include_directive : require
// kernel_map.comp with storage-buffer reads: for devices whose uniform texel buffers hold less
// than one storage binding (Context::texel_reads).
#define STORAGE_READS 1
#include "kernel_map.glsl"
