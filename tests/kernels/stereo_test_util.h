// Synthetic disparity images for the stereo kernel tests: piecewise planes (two depth layers
// with a step edge), sub-pixel noise, and optional invalid pixels of every kind.
#pragma once
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace pomona::test {

inline std::vector<float> SyntheticDisparity(int w, int h, uint64_t seed, float invalid_fraction = 0.f) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  const float a = 20 + 40 * u(rng), gx = 0.05f * (u(rng) - 0.5f), gy = 0.05f * (u(rng) - 0.5f);
  const float step = 5 + 20 * u(rng), cx = w * (0.3f + 0.4f * u(rng)), cy = h * (0.3f + 0.4f * u(rng));
  const float rad = 0.25f * std::min(w, h) * (0.5f + u(rng));
  std::vector<float> d(size_t(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      float v = a + gx * x + gy * y + 1.5f * (u(rng) - 0.5f);
      if ((x - cx) * (x - cx) + (y - cy) * (y - cy) < rad * rad) v += step;
      if (invalid_fraction > 0 && u(rng) < invalid_fraction) {
        const float kinds[4] = {0.f, -3.f, std::numeric_limits<float>::quiet_NaN(),
                                std::numeric_limits<float>::infinity()};
        v = kinds[int(u(rng) * 4) & 3];
      }
      d[size_t(y) * w + x] = v;
    }
  return d;
}

// Max |a - b| over pixels where `use` is set (1e30 where either is not finite).
inline double MaxDiff(const std::vector<float>& a, const std::vector<float>& b, const std::vector<bool>& use) {
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i)
    if (use[i]) m = std::max(m, std::isfinite(a[i]) && std::isfinite(b[i]) ? std::abs(double(a[i]) - b[i]) : 1e30);
  return m;
}

}  // namespace pomona::test
