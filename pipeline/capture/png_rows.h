// A PNG's first rows only, as BGR 8-bit (what cv::imdecode(IMREAD_COLOR) gives for the same
// rows), the rows past them zero: the stereo matcher's right image needs only the rows down to
// the masks' band. The captures' own kind (8-bit RGB or RGBA, not interlaced) is inflated whole
// by libdeflate, about twice zlib's rate, and only the rows asked for are unfiltered; any other
// PNG goes through libpng's sequential reader, which stops inflating after `rows` rows.
// Interlaced files (whose first pass spans every row) decode whole.
#pragma once
#include <opencv2/core.hpp>
#include <string>
#include <string_view>

#include "runtime/result.h"

namespace pomona {

// `bytes`: the whole file (signature and IEND already checked); `path` names it in errors.
Result<cv::Mat3b> DecodePngRows(std::string_view bytes, int rows, const std::string& path);
// The whole PNG as 8-bit luma, as cv::imdecode(IMREAD_GRAYSCALE) gives it (libpng's
// rgb-to-gray with OpenCV's weights).
Result<cv::Mat1b> DecodePngGray(std::string_view bytes, const std::string& path);

}  // namespace pomona
