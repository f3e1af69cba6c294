// Synthetic fruitlet-like point segments for the cloud kernel tests: noisy sphere caps of a
// few millimetres at 0.2-0.5 m, a few far outliers, and dead slots (w = 0).
#pragma once
#include <cmath>
#include <random>
#include <vector>

#include "kernels/cloud/cloud_layout.h"
#include "runtime/stream.h"

namespace pomona::test {

struct SegmentedPoints {
  std::vector<uint32_t> segs_per_image, capacity, ids;
  std::vector<float> pts4;  // 4 floats per slot, segments back to back
};

inline std::vector<float> FruitletPoints(std::mt19937_64& rng, size_t n, float dead_fraction = 0.f,
                                         float outlier_fraction = 0.02f) {
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::normal_distribution<float> g(0.f, 1.f);
  const float cx = 0.2f * (u(rng) - 0.5f), cy = 0.2f * (u(rng) - 0.5f), cz = 0.2f + 0.3f * u(rng);
  const float r = 0.004f + 0.006f * u(rng);
  std::vector<float> p;
  for (size_t i = 0; i < n; ++i) {
    float th = 3.14159f * 0.5f * u(rng), ph = 6.28318f * u(rng);
    float x = cx + r * std::sin(th) * std::cos(ph), y = cy + r * std::sin(th) * std::sin(ph),
          z = cz - r * std::cos(th);
    x += 0.0002f * g(rng), y += 0.0002f * g(rng), z += 0.0003f * g(rng);
    if (u(rng) < outlier_fraction) z += 0.01f + 0.05f * u(rng);
    const float w = u(rng) < dead_fraction ? 0.f : 1.f;
    p.insert(p.end(), {x, y, z, w});
  }
  return p;
}

inline SegmentedPoints RandomSegments(uint64_t seed, const std::vector<std::vector<size_t>>& sizes,
                                      float dead_fraction = 0.f) {
  std::mt19937_64 rng(seed);
  SegmentedPoints s;
  uint32_t id = 1;
  for (const auto& img : sizes) {
    s.segs_per_image.push_back(static_cast<uint32_t>(img.size()));
    for (size_t n : img) {
      auto p = FruitletPoints(rng, n, dead_fraction);
      s.pts4.insert(s.pts4.end(), p.begin(), p.end());
      s.capacity.push_back(static_cast<uint32_t>(n));
      s.ids.push_back(id++ * 3);
    }
  }
  return s;
}

template <typename T>
std::unique_ptr<Buffer> UploadVec(const std::shared_ptr<Context>& ctx, const std::vector<T>& v) {
  std::vector<T> w = v;
  if (w.empty()) w.resize(1);
  return Buffer::FromHost<T>(ctx, w).value();
}

template <typename T>
std::vector<T> ReadVec(const Buffer& b, size_t n) {
  return b.Read<T>(n).value();
}

}  // namespace pomona::test
