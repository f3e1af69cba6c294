// Bilateral: the paper's bilateral filter on disparity (d = 15, sigmaColor 1, sigmaSpace 10),
// cv::bilateralFilter(CV_32F) semantics: circular window, 4096-bin exp LUT over the image's
// [min, max] range with linear interpolation, centre weight 1, BORDER_REFLECT_101.
// Invalid-pixel rule (documented, tested): pixels <= 0 or non-finite are invalid; they never
// contribute (as NaN pixels do in OpenCV), the LUT range is taken over valid pixels only, and
// an invalid centre stays invalid (written 0) instead of being filled by its neighbours.
// Many images of one size go through one dispatch.
#pragma once
#include <memory>
#include <vector>

#include "kernels/stereo/image_batch.h"
#include "runtime/buffer.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"

namespace pomona {

struct BilateralParams {
  int diameter = 15;
  double sigma_color = 1.0;
  double sigma_space = 10.0;
};

// Per-image colour tables: LUT (kLutStride floats per image, bins + 2 used) and scale index (< 0: flat image,
// copied as OpenCV does).
struct BilateralTables {
  std::vector<float> lut;
  std::vector<float> scale;
};

class Bilateral {
 public:
  static constexpr int kBins = 4096;
  static constexpr int kLutStride = 4112;  // floats per image in the LUT buffer (bins + 2, padded)
  static Result<Bilateral> Create(std::shared_ptr<Context> ctx, const BilateralParams& params = {});
  struct Tap {  // one window offset and its spatial weight
    int dx, dy;
    float w;
  };
  int radius() const { return radius_; }

  // Host: the colour tables of `count` images of w x h (from their valid pixels).
  BilateralTables Tables(const float* images, uint32_t count, uint32_t w, uint32_t h) const;
  Status Upload(const BilateralTables& t, std::unique_ptr<Buffer>& lut, std::unique_ptr<Buffer>& scale) const;

  // dst = filter(src) for `count` images of w x h stored back to back.
  Status Record(Stream& s, const Buffer& src, const Buffer& lut, const Buffer& scale, Buffer& dst, uint32_t w,
                uint32_t h, uint32_t count) const;

  // Plain CPU version of the same rule (the scalar path of OpenCV's code).
  static void Reference(const float* src, float* dst, int w, int h, const BilateralParams& params = {});

 private:
  static void FilterSpan(const float* src, float* dst, int w, int h, int y, int x0, int x1, const std::vector<Tap>& taps,
                         const float* lut, float scale);
  static void FilterRows(const float* src, float* dst, int w, int h, int y0, int y1, const std::vector<Tap>& taps,
                         const float* lut, float scale);
  std::vector<Tap> Taps() const;
  Status RecordNative(Stream& s, const Buffer& src, const Buffer& lut, const Buffer& scale, Buffer& dst, uint32_t w,
                      uint32_t h, uint32_t count) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_;
  std::shared_ptr<Buffer> taps_;
  BilateralParams params_;
  int radius_ = 7;
  uint32_t taps_count_ = 0;
  uint32_t wg_ = 64, per_ = 4;
};

}  // namespace pomona
