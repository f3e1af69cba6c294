#include "pipeline/capture/rle.h"

#include <algorithm>

namespace pomona {

Rle EncodeRle(const cv::Mat1b& mask) {
  Rle r;
  r.height = mask.rows;
  r.width = mask.cols;
  uint8_t cur = 0;
  uint32_t run = 0;
  for (int x = 0; x < mask.cols; ++x) {
    for (int y = 0; y < mask.rows; ++y) {
      const uint8_t v = mask(y, x) ? 1 : 0;
      if (v != cur) {
        r.counts.push_back(run);
        run = 0;
        cur = v;
      }
      ++run;
    }
  }
  r.counts.push_back(run);
  return r;
}

namespace {

Status CheckRle(const Rle& rle) {
  if (rle.height <= 0 || rle.width <= 0) return Fail("RLE size [" + std::to_string(rle.height) + ", " + std::to_string(rle.width) + "] is not positive");
  const uint64_t total = static_cast<uint64_t>(rle.height) * rle.width;
  if (total > kMaxRlePixels)
    return Fail("RLE size [" + std::to_string(rle.height) + ", " + std::to_string(rle.width) + "] is over " +
                std::to_string(kMaxRlePixels) + " pixels");
  uint64_t sum = 0;
  for (uint32_t c : rle.counts) sum += c;
  if (sum > total)
    return Fail("RLE runs cover " + std::to_string(sum) + " pixels, more than the " + std::to_string(rle.height) +
                "x" + std::to_string(rle.width) + " image (" + std::to_string(total) + ")");
  if (sum < total)
    return Fail("RLE runs cover " + std::to_string(sum) + " pixels, fewer than the " + std::to_string(rle.height) +
                "x" + std::to_string(rle.width) + " image (" + std::to_string(total) + ")");
  return {};
}

// Calls f(x, y, n) for each piece of a run of ones within one column (n pixels down from (x, y)).
template <typename F>
void ForEachOnPiece(const Rle& rle, F&& f) {
  const uint64_t h = uint64_t(rle.height);
  uint64_t pos = 0;
  bool on = false;
  for (uint32_t c : rle.counts) {
    for (uint64_t left = on ? c : 0, at = pos; left > 0;) {
      const int x = int(at / h), y = int(at % h), n = int(std::min<uint64_t>(left, h - uint64_t(y)));
      f(x, y, n);
      at += uint64_t(n), left -= uint64_t(n);
    }
    pos += c;
    on = !on;
  }
}

cv::Rect BoxOf(const Rle& rle) {
  int x0 = INT32_MAX, y0 = INT32_MAX, x1 = -1, y1 = -1;
  ForEachOnPiece(rle, [&](int x, int y, int n) {
    x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y + n - 1);
  });
  return x1 < 0 ? cv::Rect() : cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
}

}  // namespace

// Each run of ones, column by column (a mask has a few thousand pixels: writing them down the
// columns costs less than transposing the whole image), into the box the runs span.
Result<cv::Mat1b> DecodeRleBox(const Rle& rle, cv::Rect* bbox) {
  POMONA_TRY(CheckRle(rle));
  const cv::Rect box = BoxOf(rle);
  cv::Mat1b out(box.height, box.width, uint8_t(0));
  ForEachOnPiece(rle, [&](int x, int y, int n) {
    for (int k = 0; k < n; ++k) out(y - box.y + k, x - box.x) = 255;
  });
  *bbox = box;
  return out;
}

Result<cv::Mat1b> DecodeRle(const Rle& rle, cv::Rect* bbox) {
  cv::Rect box;
  POMONA_ASSIGN(cv::Mat1b inside, DecodeRleBox(rle, &box));
  cv::Mat1b out(rle.height, rle.width, uint8_t(0));
  if (box.area() > 0) inside.copyTo(out(box));
  if (bbox) *bbox = box;
  return out;
}

std::string RleToString(const std::vector<uint32_t>& counts) {
  std::string s;
  for (size_t i = 0; i < counts.size(); ++i) {
    long long x = counts[i];
    if (i > 2) x -= static_cast<long long>(counts[i - 2]);
    bool more = true;
    while (more) {
      long long c = x & 0x1f;
      x >>= 5;
      more = (c & 0x10) ? x != -1 : x != 0;
      if (more) c |= 0x20;
      s.push_back(static_cast<char>(c + 48));
    }
  }
  return s;
}

Result<std::vector<uint32_t>> RleFromString(const std::string& s) {
  std::vector<uint32_t> counts;
  size_t p = 0;
  while (p < s.size()) {
    long long x = 0;
    int k = 0;
    bool more = true;
    while (more) {
      if (p >= s.size()) return Fail("compressed RLE string ends inside a number");
      const int c = s[p] - 48;
      if (c < 0 || c > 63) return Fail("compressed RLE string has an invalid character");
      // 8 characters carry 40 bits, more than any uint32 run difference needs; a longer
      // number would shift past 64 bits or overflow when the run two back is added.
      if (k > 7) return Fail("compressed RLE string has an over-long number");
      x |= static_cast<long long>(c & 0x1f) << (5 * k);
      more = c & 0x20;
      ++p;
      ++k;
      if (!more && (c & 0x10)) x |= -1LL << (5 * k);
    }
    if (counts.size() > 2) x += counts[counts.size() - 2];
    if (x < 0 || x > 0xffffffffLL) return Fail("compressed RLE string decodes to a negative or huge run");
    counts.push_back(static_cast<uint32_t>(x));
  }
  return counts;
}

}  // namespace pomona
