// A PNG's first rows only: libpng's sequential reader stopped after `rows` rows, as BGR 8-bit
// (what cv::imdecode(IMREAD_COLOR) gives for the same rows), the rows past them zero. The
// stereo matcher's right image needs only the rows down to the masks' band; the rest of its
// inflate is skipped. Interlaced files (whose first pass spans every row) decode whole.
#pragma once
#include <opencv2/core.hpp>
#include <string>
#include <string_view>

#include "runtime/result.h"

namespace pomona {

// `bytes`: the whole file (signature and IEND already checked); `path` names it in errors.
Result<cv::Mat3b> DecodePngRows(std::string_view bytes, int rows, const std::string& path);

}  // namespace pomona
