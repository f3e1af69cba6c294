#include "pipeline/capture/image_file.h"

#include <png.h>
// jpeglib.h needs FILE and size_t declared before it.
#include <cstdio>
#include <jpeglib.h>
#include <jerror.h>

#include <algorithm>
#include <csetjmp>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string_view>
#include <vector>

#include "pipeline/capture/file_util.h"
#include "pipeline/capture/png_rows.h"

namespace pomona {
namespace {

constexpr std::string_view kPngSignature("\x89PNG\r\n\x1a\n", 8);

// libjpeg reports through error_exit, which must not return: a longjmp back to the caller,
// the message kept for its one line.
struct JpegError {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

[[noreturn]] void JpegExit(j_common_ptr c) {
  auto* e = reinterpret_cast<JpegError*>(c->err);
  c->err->format_message(c, e->message);
  std::longjmp(e->jump, 1);
}

// Warnings stay off stderr, but a stream that ends early (libjpeg would pad it with grey and
// carry on) is a torn file: an error.
void JpegWarning(j_common_ptr c, int level) {
  if (level < 0 && c->err->msg_code == JWRN_JPEG_EOF) JpegExit(c);
}

Result<cv::Mat> DecodeJpeg(std::string_view bytes, const std::string& path, ImageMode mode) {
  jpeg_decompress_struct cinfo{};
  JpegError err{};
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = JpegExit;
  err.mgr.emit_message = JpegWarning;
  cv::Mat out;
  if (setjmp(err.jump)) {
    jpeg_destroy_decompress(&cinfo);
    return Fail(path + ": cannot decode JPEG (" + err.message + ")");
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, reinterpret_cast<const unsigned char*>(bytes.data()), static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&cinfo, TRUE);
  if (cinfo.num_components != 1 && cinfo.num_components != 3) {
    jpeg_destroy_decompress(&cinfo);
    return Fail(path + ": JPEG of " + std::to_string(cinfo.num_components) +
                " components (only grey and colour JPEGs are read)");
  }
  if (uint64_t{cinfo.image_width} * cinfo.image_height > (uint64_t{1} << 28)) {
    jpeg_destroy_decompress(&cinfo);
    return Fail(path + ": image of " + std::to_string(cinfo.image_width) + "x" + std::to_string(cinfo.image_height) +
                " pixels is too large");
  }
  const bool gray = mode == ImageMode::kGray;
  cinfo.out_color_space = gray ? JCS_GRAYSCALE : JCS_EXT_BGR;
  jpeg_start_decompress(&cinfo);
  out = cv::Mat(int(cinfo.output_height), int(cinfo.output_width), gray ? CV_8UC1 : CV_8UC3);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = out.ptr<uint8_t>(int(cinfo.output_scanline));
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return out;
}

void AppendToString(png_structp png, png_bytep data, png_size_t n) {
  static_cast<std::string*>(png_get_io_ptr(png))->append(reinterpret_cast<const char*>(data), n);
}
void NoFlush(png_structp) {}
void PngQuiet(png_structp, png_const_charp) {}
[[noreturn]] void PngAbort(png_structp png, png_const_charp) { png_longjmp(png, 1); }

}  // namespace

Result<cv::Mat> ReadImage(const std::string& path, ImageMode mode) {
  auto read = ReadFileReused(path);
  if (!read.ok()) return Fail(read.error());
  const std::string_view bytes = *read;
  if (bytes.substr(0, 8) == kPngSignature) {
    if (mode == ImageMode::kGray) {
      POMONA_ASSIGN(cv::Mat1b g, DecodePngGray(bytes, path));
      return cv::Mat(g);
    }
    POMONA_ASSIGN(cv::Mat3b c, DecodePngRows(bytes, std::numeric_limits<int>::max(), path));
    return cv::Mat(c);
  }
  if (bytes.size() >= 3 && bytes.substr(0, 3) == std::string_view("\xff\xd8\xff", 3))
    return DecodeJpeg(bytes, path, mode);
  return Fail(path + ": not a PNG or JPEG image");
}

Result<std::string> EncodePng(const cv::Mat& img, int compression) {
  const int depth = img.depth(), channels = img.channels();
  if (img.empty() || (depth != CV_8U && depth != CV_16U) || (channels != 1 && channels != 3 && channels != 4))
    return Fail("PNG: only 8- or 16-bit images of 1, 3 or 4 channels are written");
  std::string out;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, PngAbort, PngQuiet);
  if (!png) return Fail("PNG: cannot start the encoder");
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    return Fail("PNG: cannot start the encoder");
  }
  std::vector<png_bytep> rows(static_cast<size_t>(img.rows));
  for (int y = 0; y < img.rows; ++y) rows[size_t(y)] = const_cast<png_bytep>(img.ptr<uint8_t>(y));
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return Fail("PNG: encoding failed");
  }
  png_set_write_fn(png, &out, AppendToString, NoFlush);
  // As OpenCV's PNG encoder: a level asked for uses zlib's default strategy; none asked for,
  // level 1 with the Sub filter and the run-length strategy.
  if (compression >= 0) {
    png_set_compression_level(png, std::min(compression, 9));
    png_set_compression_strategy(png, 0);  // Z_DEFAULT_STRATEGY
  } else {
    png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
    png_set_compression_level(png, 1);      // Z_BEST_SPEED
    png_set_compression_strategy(png, 3);   // Z_RLE
  }
  png_set_IHDR(png, info, png_uint_32(img.cols), png_uint_32(img.rows), depth == CV_8U ? 8 : 16,
               channels == 1   ? PNG_COLOR_TYPE_GRAY
               : channels == 3 ? PNG_COLOR_TYPE_RGB
                               : PNG_COLOR_TYPE_RGBA,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  png_set_bgr(png);
  if (depth == CV_16U) png_set_swap(png);  // PNG's samples are big-endian
  png_write_image(png, rows.data());
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return out;
}

Result<std::string> EncodeJpeg(const cv::Mat& bgr, int quality) {
  if (bgr.empty() || bgr.type() != CV_8UC3) return Fail("JPEG: only 8-bit BGR images are written");
  jpeg_compress_struct cinfo{};
  JpegError err{};
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = JpegExit;
  err.mgr.emit_message = JpegWarning;
  unsigned char* buf = nullptr;
  unsigned long size = 0;
  if (setjmp(err.jump)) {
    jpeg_destroy_compress(&cinfo);
    std::free(buf);
    return Fail(std::string("JPEG: encoding failed (") + err.message + ")");
  }
  jpeg_create_compress(&cinfo);
  jpeg_mem_dest(&cinfo, &buf, &size);
  cinfo.image_width = JDIMENSION(bgr.cols);
  cinfo.image_height = JDIMENSION(bgr.rows);
  cinfo.input_components = 3;
  cinfo.in_color_space = JCS_EXT_BGR;
  jpeg_set_defaults(&cinfo);
  jpeg_set_quality(&cinfo, std::clamp(quality, 1, 100), TRUE);
  jpeg_start_compress(&cinfo, TRUE);
  while (cinfo.next_scanline < cinfo.image_height) {
    JSAMPROW row = const_cast<JSAMPROW>(bgr.ptr<uint8_t>(int(cinfo.next_scanline)));
    jpeg_write_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_compress(&cinfo);
  std::string out(reinterpret_cast<const char*>(buf), size);
  jpeg_destroy_compress(&cinfo);
  std::free(buf);
  return out;
}

Status WritePng(const std::string& path, const cv::Mat& img, int compression) {
  auto png = EncodePng(img, compression);
  if (!png.ok()) return Fail(path + ": " + png.error());
  return WriteFileAtomic(path, *png);
}

}  // namespace pomona
