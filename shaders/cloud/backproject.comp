#version 450
#extension GL_GOOGLE_include_directive : require
// Back-projection of mask pixels: slot i holds pixel index pix[i] of its segment's image (its
// disparity read from the image's packed rows; pixels of other rows give w = 0);
// with d the disparity there, z = fx * B / (d + doffs), x = (u - cx) z / fx, y = (v - cy) z / fy.
// Invalid disparity (<= 0, non-finite), d + doffs <= 0 and z > zmax (tested as
// fx * B > zmax * (d + doffs), no division) give w = 0; kept points have w = 1.
#include "common.glsl"
#include "cloud.glsl"

layout(constant_id = 1) const uint PER = 16;

layout(std430, binding = 0) readonly buffer Images { CloudImage images[]; };
layout(std430, binding = 1) readonly buffer Segs { CloudSegment segs[]; };
layout(std430, binding = 2) readonly buffer SegOf { uint seg_of[]; };
layout(std430, binding = 3) readonly buffer Pix { uint pix[]; };
layout(std430, binding = 4) readonly buffer Disp { float disp[]; };
layout(std430, binding = 5) writeonly buffer Pts { vec4 pts[]; };
layout(push_constant) uniform P { uint n; } p;

void main() {
  [[unroll]] for (uint k = 0; k < PER; ++k) {
    uint i = strided_index(k, PER);
    if (i >= p.n) continue;
    vec4 outp = vec4(0.0);
    uint s = seg_of[i];
    uint px = pix[i];
    CloudImage im = images[segs[s].a.z];
    if (px >= im.dims.w * im.dims.x && px < im.dims.x * im.dims.y) {  // a packed row (cloud_layout.h)
      float d = disp[im.dims.z + (px - im.dims.w * im.dims.x)];
      if (valid_disparity(d)) {
        precise float dd = d + im.rig.y;
        precise float fb = im.cam.x * im.rig.x;
        precise float lim = im.rig.z * dd;
        if (dd > 0.0 && !(fb > lim)) {
          uint v = px / im.dims.x, u = px - v * im.dims.x;
          precise float z = fb / dd;
          precise float x = (float(u) - im.cam.z) * z / im.cam.x;
          precise float y = (float(v) - im.cam.w) * z / im.cam.y;
          outp = vec4(x, y, z, 1.0);
        }
      }
    }
    pts[i] = outp;
  }
}
