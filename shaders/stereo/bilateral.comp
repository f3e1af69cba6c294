#version 450
#extension GL_GOOGLE_include_directive : require
// Bilateral filter on a single-channel float image with cv::bilateralFilter(CV_32F) semantics:
// circular window of radius R (taps and space weights in `taps`, OpenCV's order, centre
// excluded), colour weight from OpenCV's 4096-bin exp LUT with linear interpolation, the centre
// added last with weight 1, BORDER_REFLECT_101. Invalid pixels (<= 0 or non-finite) never
// contribute; an invalid centre stays invalid and is written as 0 (OpenCV would fill it).
// Several images of the same size are filtered at once (push n = images * w * h).
#include "common.glsl"

layout(constant_id = 1) const uint PER = 4;     // pixels per invocation
layout(constant_id = 2) const uint TAPS = 148;  // window taps without the centre
layout(constant_id = 3) const uint BINS = 4096; // LUT bins (LUT holds BINS + 2 entries)
layout(constant_id = 4) const uint STRIDE = 4112;

layout(std430, binding = 0) readonly buffer Src { float src[]; };
layout(std430, binding = 1) readonly buffer Taps { vec4 taps[]; };   // (dx, dy, weight, 0)
layout(std430, binding = 2) readonly buffer Lut { float lut[]; };    // per image: STRIDE (BINS + 2 used)
layout(std430, binding = 3) readonly buffer Scale { float scale_index[]; };  // per image; < 0: copy
layout(std430, binding = 4) writeonly buffer Dst { float dst[]; };
layout(push_constant) uniform P { uint w, h, n, img0; } p;

bool valid(float v) { return valid_disparity(v); }

int reflect101(int x, int n) {
  if (x < 0) x = -x;
  if (x >= n) x = 2 * n - 2 - x;
  return clamp(x, 0, n - 1);
}

void main() {
  const uint plane = p.w * p.h;
  [[unroll]] for (uint k = 0; k < PER; ++k) {
    uint i = strided_index(k, PER);
    if (i >= p.n) continue;
    uint img = i / plane, r = i - img * plane;
    int y = int(r / p.w), x = int(r - uint(y) * p.w);
    uint base = img * plane;
    float v0 = src[i];
    float si = scale_index[p.img0 + img];
    if (!valid(v0)) { dst[i] = 0.0; continue; }
    if (si < 0.0) { dst[i] = v0; continue; }  // flat image: OpenCV copies it
    uint lbase = (p.img0 + img) * STRIDE;
    precise float sum = 0.0, wsum = 0.0;
    for (uint t = 0; t < TAPS; ++t) {
      vec4 tp = taps[t];
      int xx = reflect101(x + int(tp.x), int(p.w)), yy = reflect101(y + int(tp.y), int(p.h));
      float v = src[base + uint(yy) * p.w + uint(xx)];
      if (!valid(v)) continue;
      precise float alpha = abs(v - v0) * si;
      uint idx = min(uint(alpha), BINS);
      alpha -= float(idx);
      float l0 = lut[lbase + idx], l1 = lut[lbase + idx + 1u];
      precise float wgt = tp.z * (l0 + alpha * (l1 - l0));
      wsum += wgt;
      sum += v * wgt;
    }
    dst[i] = (sum + v0) / (wsum + 1.0);
  }
}
