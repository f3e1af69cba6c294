#include "kernels/stereo/bilateral.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include "runtime/schedule.h"

namespace pomona {

namespace {
struct BilateralPush {
  uint32_t w, h, n, img0;
  static constexpr const char* kFields = "w h n img0";
};
}  // namespace
namespace {

using Tap = Bilateral::Tap;

// OpenCV's window: rows i = -r..r, columns j = -r..r, sqrt(i^2 + j^2) <= r, centre excluded.
std::vector<Tap> MakeTaps(int radius, double sigma_space) {
  const double gauss_space_coeff = -0.5 / (sigma_space * sigma_space);
  std::vector<Tap> taps;
  for (int i = -radius; i <= radius; ++i)
    for (int j = -radius; j <= radius; ++j) {
      const double r = std::sqrt(double(i) * i + double(j) * j);
      if (r > radius || (i == 0 && j == 0)) continue;
      taps.push_back({j, i, static_cast<float>(std::exp(r * r * gauss_space_coeff))});
    }
  return taps;
}

int RadiusOf(const BilateralParams& p) {
  const double ss = p.sigma_space <= 0 ? 1 : p.sigma_space;
  int radius = p.diameter <= 0 ? static_cast<int>(std::lround(ss * 1.5)) : p.diameter / 2;
  return std::max(radius, 1);
}

// One image's table, as OpenCV builds it (LUT computed in double, stored as float).
void ImageTable(const float* img, size_t n, const BilateralParams& p, float* lut, float* scale) {
  double mn = DBL_MAX, mx = -DBL_MAX;
  for (size_t i = 0; i < n; ++i)
    if (ValidDisparity(img[i])) {
      mn = std::min<double>(mn, img[i]);
      mx = std::max<double>(mx, img[i]);
    }
  const double sc = p.sigma_color <= 0 ? 1 : p.sigma_color;
  const double gauss_color_coeff = -0.5 / (sc * sc);
  if (mn > mx || std::abs(mn - mx) < FLT_EPSILON) {
    *scale = -1.f;
    std::fill(lut, lut + Bilateral::kBins + 2, 0.f);
    return;
  }
  const float len = static_cast<float>(mx - mn);
  const float scale_index = Bilateral::kBins / len;
  float last = 1.f;
  for (int i = 0; i < Bilateral::kBins + 2; ++i) {
    if (last > 0.f) {
      const double val = i / scale_index;
      lut[i] = static_cast<float>(std::exp(val * val * gauss_color_coeff));
      last = lut[i];
    } else {
      lut[i] = 0.f;
    }
  }
  *scale = scale_index;
}

}  // namespace

Result<Bilateral> Bilateral::Create(std::shared_ptr<Context> ctx, const BilateralParams& params) {
  Bilateral op;
  op.ctx_ = ctx;
  op.params_ = params;
  op.radius_ = RadiusOf(params);
  auto taps = MakeTaps(op.radius_, params.sigma_space <= 0 ? 1 : params.sigma_space);
  op.taps_count_ = static_cast<uint32_t>(taps.size());
  std::vector<float> t4;
  for (const auto& t : taps) t4.insert(t4.end(), {float(t.dx), float(t.dy), t.w, 0.f});
  POMONA_ASSIGN(auto buf, Buffer::FromHost<float>(ctx, t4));
  op.taps_ = std::move(buf);
  const Launch launch = LaunchFor(*ctx, {op.wg_, op.per_});  // by device type
  op.wg_ = launch.wg, op.per_ = launch.per;
  POMONA_ASSIGN(op.kernel_, Kernel::Create(ctx, KernelSpec::For<BilateralPush>("bilateral", 5, {op.wg_, op.per_, op.taps_count_, kBins, kLutStride})));
  return op;
}

BilateralTables Bilateral::Tables(const float* images, uint32_t count, uint32_t w, uint32_t h) const {
  BilateralTables t;
  t.lut.resize(size_t(count) * kLutStride);
  t.scale.resize(count);
  const size_t plane = size_t(w) * h;
  for (uint32_t i = 0; i < count; ++i)
    ImageTable(images + i * plane, plane, params_, t.lut.data() + size_t(i) * kLutStride, &t.scale[i]);
  return t;
}

Status Bilateral::Upload(const BilateralTables& t, std::unique_ptr<Buffer>& lut,
                         std::unique_ptr<Buffer>& scale) const {
  POMONA_ASSIGN(lut, Buffer::FromHost<float>(ctx_, t.lut));
  POMONA_ASSIGN(scale, Buffer::FromHost<float>(ctx_, t.scale));
  return {};
}

Status Bilateral::Record(Stream& s, const Buffer& src, const Buffer& lut, const Buffer& scale, Buffer& dst,
                         uint32_t w, uint32_t h, uint32_t count) const {
  if (w <= uint32_t(radius_) || h <= uint32_t(radius_))
    return Fail("bilateral: image of " + std::to_string(w) + "x" + std::to_string(h) +
                " is smaller than the filter window (radius " + std::to_string(radius_) + ")");
  const ImageBatch batch{w, h, count};
  POMONA_TRY(CheckImageBuffers("bilateral", batch, {&src, &dst}));
  if (lut.bytes() < uint64_t(count) * kLutStride * 4 || scale.bytes() < uint64_t(count) * 4)
    return Fail("bilateral: colour tables smaller than " + std::to_string(count) + " images");
  if (s.native()) return RecordNative(s, src, lut, scale, dst, w, h, count);
  const uint64_t per_group = uint64_t(wg_) * per_;
  return ForEachImageRun(*ctx_, "bilateral", batch, per_group, [&](uint64_t i0, uint64_t c) {
    const uint64_t n = c * batch.plane();
    const BilateralPush push{w, h, static_cast<uint32_t>(n), static_cast<uint32_t>(i0)};
    s.Dispatch(*kernel_,
               {batch.Images(src, i0, c), BufferView(*taps_), BufferView(lut), BufferView(scale), batch.Images(dst, i0, c)},
               push, DispatchGroups(n, per_group), 1, 1, "bilateral");
  });
}

// Rows [y0, y1) of one image with its colour table (the rule of the header comment).
void Bilateral::FilterRows(const float* src, float* dst, int w, int h, int y0, int y1, const std::vector<Tap>& taps,
                           const float* lut, float scale) {
  for (int y = y0; y < y1; ++y) FilterSpan(src, dst, w, h, y, 0, w, taps, lut, scale);
}

// Pixels [x0, x1) of row y (the rule of the header comment).
void Bilateral::FilterSpan(const float* src, float* dst, int w, int h, int y, int x0, int x1,
                           const std::vector<Tap>& taps, const float* lut, float scale) {
  auto refl = [](int x, int n) {
    if (x < 0) x = -x;
    if (x >= n) x = 2 * n - 2 - x;
    return std::clamp(x, 0, n - 1);
  };
  for (int x = x0; x < x1; ++x) {
      const float v0 = src[y * w + x];
      float& out = dst[y * w + x];
      if (!ValidDisparity(v0)) { out = 0.f; continue; }
      if (scale < 0) { out = v0; continue; }
      float sum = 0, wsum = 0;
      for (const auto& t : taps) {
        const float v = src[refl(y + t.dy, h) * w + refl(x + t.dx, w)];
        if (!ValidDisparity(v)) continue;
        float alpha = std::abs(v - v0) * scale;
        const int idx = std::min(static_cast<int>(alpha), kBins);
        alpha -= idx;
        const float wgt = t.w * (lut[idx] + alpha * (lut[idx + 1] - lut[idx]));
        wsum += wgt;
        sum += v * wgt;
      }
      out = (sum + v0) / (wsum + 1.f);
    }
}

void Bilateral::Reference(const float* src, float* dst, int w, int h, const BilateralParams& params) {
  const int radius = RadiusOf(params);
  const auto taps = MakeTaps(radius, params.sigma_space <= 0 ? 1 : params.sigma_space);
  std::vector<float> lut(kBins + 2);
  float scale = 0;
  ImageTable(src, size_t(w) * h, params, lut.data(), &scale);
  FilterRows(src, dst, w, h, 0, h, taps, lut.data(), scale);
}

std::vector<Bilateral::Tap> Bilateral::Taps() const {
  return MakeTaps(radius_, params_.sigma_space <= 0 ? 1 : params_.sigma_space);
}

}  // namespace pomona
