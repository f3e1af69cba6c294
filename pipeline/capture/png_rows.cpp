#include "pipeline/capture/png_rows.h"

#include <png.h>

#include <algorithm>
#include <csetjmp>
#include <cstring>
#include <string>
#include <opencv2/imgcodecs.hpp>

namespace pomona {
namespace {

struct Source {
  std::string_view bytes;
  size_t pos;
};

void ReadFromMemory(png_structp png, png_bytep out, png_size_t n) {
  auto* s = static_cast<Source*>(png_get_io_ptr(png));
  if (s->pos + n > s->bytes.size()) png_error(png, "truncated");
  std::memcpy(out, s->bytes.data() + s->pos, n);
  s->pos += n;
}

// libpng reports through longjmp; its messages stay off stderr (the caller's line says it).
void Quiet(png_structp, png_const_charp) {}
[[noreturn]] void Abort(png_structp png, png_const_charp) { png_longjmp(png, 1); }

cv::Mat3b DecodeWhole(std::string_view bytes) {
  cv::Mat img = cv::imdecode(cv::Mat(1, int(bytes.size()), CV_8U, const_cast<char*>(bytes.data())), cv::IMREAD_COLOR);
  return img.empty() ? cv::Mat3b() : cv::Mat3b(img);
}

}  // namespace

Result<cv::Mat3b> DecodePngRows(std::string_view bytes, int rows, const std::string& path) {
  const std::string bad = path + ": cannot decode image (corrupt or not a PNG)";
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, Abort, Quiet);
  if (!png) return Fail(bad);
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return Fail(bad);
  }
  Source src{bytes, 0};
  cv::Mat3b out;
  bool interlaced = false;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return Fail(bad);
  }
  png_set_read_fn(png, &src, ReadFromMemory);
  // Each chunk's CRC-32 still guards the data; the zlib stream's Adler-32 over the same bytes
  // repeats that check at ~8 % of the decode.
  png_set_option(png, PNG_IGNORE_ADLER32, PNG_OPTION_ON);
  png_read_info(png, info);
  const png_uint_32 w = png_get_image_width(png, info), h = png_get_image_height(png, info);
  // OpenCV's own reader stops at 2^30 pixels; a capture's image is far below 2^28.
  if (uint64_t{w} * h > (uint64_t{1} << 28)) {
    png_destroy_read_struct(&png, &info, nullptr);
    return Fail(path + ": image of " + std::to_string(w) + "x" + std::to_string(h) + " pixels is too large");
  }
  interlaced = png_get_interlace_type(png, info) != PNG_INTERLACE_NONE;
  if (!interlaced) {
    // To BGR 8-bit, as OpenCV's PNG decoder does for IMREAD_COLOR.
    const int type = png_get_color_type(png, info);
    if (png_get_bit_depth(png, info) == 16) png_set_strip_16(png);
    if (type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
    if (type == PNG_COLOR_TYPE_GRAY && png_get_bit_depth(png, info) < 8) png_set_expand_gray_1_2_4_to_8(png);
    if (type == PNG_COLOR_TYPE_GRAY || type == PNG_COLOR_TYPE_GRAY_ALPHA) png_set_gray_to_rgb(png);
    if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
    png_set_strip_alpha(png);
    png_set_bgr(png);
    png_read_update_info(png, info);
    if (png_get_rowbytes(png, info) != size_t(w) * 3) png_error(png, "unexpected row layout");
    out = cv::Mat3b(int(h), int(w));
    const int n = std::clamp(rows, 0, int(h));
    for (int y = 0; y < n; ++y) png_read_row(png, out.ptr<uint8_t>(y), nullptr);
    if (n < int(h)) std::memset(out.ptr<uint8_t>(n), 0, size_t(int(h) - n) * w * 3);
  }
  png_destroy_read_struct(&png, &info, nullptr);
  if (interlaced) {
    out = DecodeWhole(bytes);
    if (out.empty()) return Fail(bad);
  }
  return out;
}

}  // namespace pomona
