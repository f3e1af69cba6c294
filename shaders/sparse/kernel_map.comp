#version 450
#extension GL_GOOGLE_include_directive : require
// Kernel map, coordinates and hash table read through uniform texel buffers
// (shaders/include/kernel_map.glsl).
#include "kernel_map.glsl"
