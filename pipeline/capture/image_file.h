// Image files without OpenCV's imgcodecs: PNG through libpng (png_rows.h's reader), JPEG through
// libjpeg-turbo. imgcodecs pulls in ~140 libraries (GDAL, DICOM, HEIF, ...) whose loading and
// relocation cost every process 0.1 s at start; PNG and JPEG are all Pomona reads and writes.
// Both follow OpenCV's own codecs call for call, so pixels read and bytes written are the ones
// cv::imread and cv::imencode give (tests/pipeline/image_file_test.cpp compares them).
#pragma once
#include <opencv2/core.hpp>
#include <string>

#include "runtime/result.h"

namespace pomona {

enum class ImageMode { kColor, kGray };  // 8-bit BGR, or 8-bit luma

// A PNG or JPEG file (told apart by its first bytes) as cv::imread(path, IMREAD_COLOR or
// IMREAD_GRAYSCALE) reads it. Any other file fails with one line naming it.
Result<cv::Mat> ReadImage(const std::string& path, ImageMode mode = ImageMode::kColor);

// PNG bytes of an 8- or 16-bit image of 1, 3 (BGR) or 4 (BGRA) channels.
// `compression` 0-9 as cv::IMWRITE_PNG_COMPRESSION, or -1 for cv::imencode's default (level 1,
// Sub filter, run-length strategy).
Result<std::string> EncodePng(const cv::Mat& img, int compression = -1);
// Baseline JPEG bytes of an 8-bit BGR image at `quality` 1-100 (cv::IMWRITE_JPEG_QUALITY).
Result<std::string> EncodeJpeg(const cv::Mat& bgr, int quality);
// EncodePng, then the file through a temporary sibling renamed once complete.
Status WritePng(const std::string& path, const cv::Mat& img, int compression = -1);

}  // namespace pomona
