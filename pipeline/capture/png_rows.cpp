#include "pipeline/capture/png_rows.h"

#include <libdeflate.h>
#include <png.h>

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <optional>
#include <vector>
#include <csetjmp>
#include <cstring>
#include <limits>
#include <string>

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

uint32_t Be32(const char* p) {
  const auto* u = reinterpret_cast<const unsigned char*>(p);
  return uint32_t{u[0]} << 24 | uint32_t{u[1]} << 16 | uint32_t{u[2]} << 8 | u[3];
}

uint8_t Paeth(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  return uint8_t(pa <= pb && pa <= pc ? a : pb <= pc ? b : c);
}

// One row's filter undone in place (PNG spec 9.2), prev the row above unfiltered (zeros for the
// first). BPP as a constant lets the compiler keep the left neighbour in registers.
template <int BPP>
bool Unfilter(uint8_t type, uint8_t* cur, const uint8_t* prev, size_t n) {
  switch (type) {
    case 0: return true;
    case 1:
      for (size_t i = BPP; i < n; ++i) cur[i] = uint8_t(cur[i] + cur[i - BPP]);
      return true;
    case 2:
      for (size_t i = 0; i < n; ++i) cur[i] = uint8_t(cur[i] + prev[i]);
      return true;
    case 3:
      for (size_t i = 0; i < BPP; ++i) cur[i] = uint8_t(cur[i] + (prev[i] >> 1));
      for (size_t i = BPP; i < n; ++i) cur[i] = uint8_t(cur[i] + ((cur[i - BPP] + prev[i]) >> 1));
      return true;
    case 4:
      for (size_t i = 0; i < BPP; ++i) cur[i] = uint8_t(cur[i] + prev[i]);
      for (size_t i = BPP; i < n; ++i) cur[i] = uint8_t(cur[i] + Paeth(cur[i - BPP], prev[i], prev[i - BPP]));
      return true;
    default: return false;
  }
}

// The capture's own kind of PNG (what cv::imwrite writes: 8-bit RGB or RGBA, not interlaced):
// the IDAT chunks joined and inflated whole by libdeflate, about twice zlib's rate, then the
// first `rows` rows unfiltered into BGR. Anything else, or any flaw (a CRC, the stream, a
// filter type), returns nothing: libpng's reader then decodes the file, or names the problem.
std::optional<cv::Mat3b> DecodeRgb8(std::string_view bytes, int rows) {
  size_t pos = 8;
  uint32_t w = 0, h = 0;
  int channels = 0;
  thread_local std::vector<char> idat;
  idat.clear();
  std::string_view one_idat;
  int idat_chunks = 0;
  while (pos + 12 <= bytes.size()) {
    const uint32_t len = Be32(bytes.data() + pos);
    if (len > bytes.size() - pos - 12) return std::nullopt;
    const std::string_view type = bytes.substr(pos + 4, 4), data = bytes.substr(pos + 8, len);
    const uint32_t crc = libdeflate_crc32(0, bytes.data() + pos + 4, size_t{len} + 4);
    if (crc != Be32(bytes.data() + pos + 8 + len)) return std::nullopt;
    pos += size_t{len} + 12;
    if (type == "IHDR") {
      if (len != 13) return std::nullopt;
      w = Be32(data.data());
      h = Be32(data.data() + 4);
      const uint8_t depth = uint8_t(data[8]), color = uint8_t(data[9]);
      if (depth != 8 || (color != 2 && color != 6) || data[10] || data[11] || data[12]) return std::nullopt;
      channels = color == 2 ? 3 : 4;
    } else if (type == "IDAT") {
      if (!channels) return std::nullopt;
      if (idat_chunks++ == 1) idat.assign(one_idat.begin(), one_idat.end());
      if (idat_chunks == 1) one_idat = data;
      else idat.insert(idat.end(), data.begin(), data.end());
    } else if (type == "IEND") {
      break;
    } else if (type == "PLTE" || !(type[0] & 0x20)) {
      return std::nullopt;  // a critical chunk this path does not know
    }
  }
  if (!channels || !idat_chunks || w == 0 || h == 0 || uint64_t{w} * h > (uint64_t{1} << 28)) return std::nullopt;
  const std::string_view stream = idat_chunks == 1 ? one_idat : std::string_view(idat.data(), idat.size());
  const size_t stride = size_t{w} * channels, raw_bytes = (stride + 1) * h;
  // Deflate expands at most ~1032 times: a header promising more than its stream can hold is not
  // given the buffer it asks for.
  if (raw_bytes / 1032 > stream.size() + 64) return std::nullopt;
  thread_local std::unique_ptr<uint8_t[]> raw;  // uninitialised: the inflate fills it
  thread_local size_t raw_capacity = 0;
  if (raw_capacity < raw_bytes) raw.reset(new uint8_t[raw_bytes]), raw_capacity = raw_bytes;
  thread_local std::unique_ptr<libdeflate_decompressor, void (*)(libdeflate_decompressor*)> inflater(
      libdeflate_alloc_decompressor(), libdeflate_free_decompressor);
  if (!inflater) return std::nullopt;
  size_t got = 0;
  if (libdeflate_zlib_decompress(inflater.get(), stream.data(), stream.size(), raw.get(), raw_bytes, &got) !=
          LIBDEFLATE_SUCCESS ||
      got != raw_bytes)
    return std::nullopt;
  cv::Mat3b out(static_cast<int>(h), static_cast<int>(w));
  const int n = std::clamp(rows, 0, int(h));
  thread_local std::vector<uint8_t> zeros;
  zeros.assign(stride, 0);
  const uint8_t* prev = zeros.data();
  for (int y = 0; y < n; ++y) {
    uint8_t* cur = raw.get() + size_t(y) * (stride + 1);
    const bool ok = channels == 3 ? Unfilter<3>(cur[0], cur + 1, prev, stride) : Unfilter<4>(cur[0], cur + 1, prev, stride);
    if (!ok) return std::nullopt;
    ++cur;
    uint8_t* o = out.ptr<uint8_t>(y);
    for (uint32_t x = 0; x < w; ++x, o += 3) {
      const uint8_t* px = cur + size_t{x} * channels;
      o[0] = px[2];
      o[1] = px[1];
      o[2] = px[0];
    }
    prev = cur;
  }
  if (n < int(h)) std::memset(out.ptr<uint8_t>(n), 0, size_t(int(h) - n) * w * 3);
  return out;
}

// libpng's reader with the transforms OpenCV's PNG decoder asks for (so the same pixels as
// cv::imdecode): BGR 8-bit, or 8-bit luma through png_set_rgb_to_gray(0.299, 0.587). Rows past
// `rows` are zero and their data is never inflated; an interlaced file (its first pass spans
// every row) decodes whole.
Result<cv::Mat> DecodeWithLibpng(std::string_view bytes, int rows, const std::string& path, bool gray) {
  const std::string bad = path + ": cannot decode image (corrupt or not a PNG)";
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, Abort, Quiet);
  if (!png) return Fail(bad);
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return Fail(bad);
  }
  Source src{bytes, 0};
  cv::Mat out;
  std::vector<png_bytep> row_ptrs;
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
  const int type = png_get_color_type(png, info), channels = gray ? 1 : 3;
  if (png_get_bit_depth(png, info) == 16) png_set_strip_16(png);
  png_set_strip_alpha(png);
  if (type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if ((type & PNG_COLOR_MASK_COLOR) == 0 && png_get_bit_depth(png, info) < 8) png_set_expand_gray_1_2_4_to_8(png);
  if ((type & PNG_COLOR_MASK_COLOR) && !gray) png_set_bgr(png);
  else if (!gray) png_set_gray_to_rgb(png);
  else png_set_rgb_to_gray(png, 1, 0.299, 0.587);
  const int passes = png_set_interlace_handling(png);
  png_read_update_info(png, info);
  if (png_get_rowbytes(png, info) != size_t(w) * channels) png_error(png, "unexpected row layout");
  out = cv::Mat(int(h), int(w), gray ? CV_8UC1 : CV_8UC3);
  if (passes > 1) {
    row_ptrs.resize(h);
    for (png_uint_32 y = 0; y < h; ++y) row_ptrs[y] = out.ptr<uint8_t>(int(y));
    png_read_image(png, row_ptrs.data());
  } else {
    const int n = std::clamp(rows, 0, int(h));
    for (int y = 0; y < n; ++y) png_read_row(png, out.ptr<uint8_t>(y), nullptr);
    if (n < int(h)) std::memset(out.ptr<uint8_t>(n), 0, size_t(int(h) - n) * w * channels);
  }
  png_destroy_read_struct(&png, &info, nullptr);
  return out;
}

}  // namespace

Result<cv::Mat3b> DecodePngRows(std::string_view bytes, int rows, const std::string& path) {
  if (auto fast = DecodeRgb8(bytes, rows)) return std::move(*fast);
  POMONA_ASSIGN(cv::Mat m, DecodeWithLibpng(bytes, rows, path, false));
  return cv::Mat3b(m);
}

Result<cv::Mat1b> DecodePngGray(std::string_view bytes, const std::string& path) {
  POMONA_ASSIGN(cv::Mat m, DecodeWithLibpng(bytes, std::numeric_limits<int>::max(), path, true));
  return cv::Mat1b(m);
}

}  // namespace pomona
