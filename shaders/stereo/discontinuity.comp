#version 450
#extension GL_GOOGLE_include_directive : require
// Depth-discontinuity filter (METHOD-NOTES): with z = fB/d, a valid pixel is a discontinuity
// where max(dil - z, z - ero) / z > ratio, dil/ero the 3x3 grey dilation/erosion of z over valid
// in-image neighbours. Since z = fB/d this is d > (1 + ratio) * dmin or d < (1 - ratio) * dmax
// over the same 3x3 window (no division, so it is exact and independent of fB). The mask is
// closed with a 3x3 square (dilation, then erosion; pixels outside the image are ignored by
// both) and every pixel of the closed mask is set to 0. One fused pass: each pixel looks at
// its 7x7 neighbourhood.
#include "common.glsl"

layout(constant_id = 1) const uint PER = 4;

layout(std430, binding = 0) readonly buffer S { float d[]; };
layout(std430, binding = 1) writeonly buffer O { float o[]; };
layout(push_constant) uniform P { uint w, h, n; float ratio; } p;

bool valid(float v) { return valid_disparity(v); }

void main() {
  const uint plane = p.w * p.h;
  const int W = int(p.w), H = int(p.h);
  [[unroll]] for (uint k = 0; k < PER; ++k) {
    uint i = strided_index(k, PER);
    if (i >= p.n) continue;
    uint img = i / plane, r = i - img * plane;
    int y = int(r / p.w), x = int(r - uint(y) * p.w);
    uint base = img * plane;
    float win[49];
    for (int dy = -3; dy <= 3; ++dy)
      for (int dx = -3; dx <= 3; ++dx) {
        int xx = x + dx, yy = y + dy;
        float v = 0.0;
        if (xx >= 0 && xx < W && yy >= 0 && yy < H) v = d[base + uint(yy * W + xx)];
        win[(dy + 3) * 7 + dx + 3] = valid(v) ? v : 0.0;
      }
    // disc over the 5x5 around (x, y)
    bool disc[25];
    for (int ry = -2; ry <= 2; ++ry)
      for (int rx = -2; rx <= 2; ++rx) {
        float v = win[(ry + 3) * 7 + rx + 3];
        bool f = false;
        if (v > 0.0) {
          float dmin = v, dmax = v;
          for (int qy = -1; qy <= 1; ++qy)
            for (int qx = -1; qx <= 1; ++qx) {
              float u = win[(ry + qy + 3) * 7 + rx + qx + 3];
              if (u > 0.0) { dmin = min(dmin, u); dmax = max(dmax, u); }
            }
          precise float hi = (1.0 + p.ratio) * dmin;
          precise float lo = (1.0 - p.ratio) * dmax;
          f = v > hi || v < lo;
        }
        disc[(ry + 2) * 5 + rx + 2] = f;
      }
    // closing: AND over in-image q in N(p) of (OR over in-image s in N(q) of disc(s))
    bool closed = true;
    for (int qy = -1; qy <= 1; ++qy)
      for (int qx = -1; qx <= 1; ++qx) {
        int X = x + qx, Y = y + qy;
        if (X < 0 || X >= W || Y < 0 || Y >= H) continue;
        bool any_d = false;
        for (int sy = -1; sy <= 1; ++sy)
          for (int sx = -1; sx <= 1; ++sx) {
            int XX = X + sx, YY = Y + sy;
            if (XX < 0 || XX >= W || YY < 0 || YY >= H) continue;
            any_d = any_d || disc[(qy + sy + 2) * 5 + qx + sx + 2];
          }
        closed = closed && any_d;
      }
    float c = win[24];
    o[i] = (closed || !(c > 0.0)) ? 0.0 : c;
  }
}
