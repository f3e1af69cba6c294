#include "pipeline/capture/pfm.h"

#include <cmath>
#include <cstring>
#include <sstream>

#include "pipeline/capture/file_util.h"

namespace pomona {

Result<cv::Mat1f> ReadPfm(const std::string& path) {
  POMONA_ASSIGN(std::string bytes, ReadTextFile(path));
  // Header: "Pf\n<w> <h>\n<scale>\n" (whitespace-separated tokens, one whitespace after scale).
  size_t pos = 0;
  auto token = [&](std::string* t) {
    while (pos < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[pos]))) ++pos;
    size_t b = pos;
    while (pos < bytes.size() && !std::isspace(static_cast<unsigned char>(bytes[pos]))) ++pos;
    *t = bytes.substr(b, pos - b);
    return !t->empty();
  };
  std::string magic, ws, hs, ss;
  if (!token(&magic) || (magic != "Pf" && magic != "PF")) return Fail(path + ": not a PFM file (bad magic)");
  if (magic == "PF") return Fail(path + ": colour PFM (PF) is not supported, expected a single-channel disparity (Pf)");
  if (!token(&ws) || !token(&hs) || !token(&ss)) return Fail(path + ": truncated PFM header");
  char* e1 = nullptr;
  char* e2 = nullptr;
  char* e3 = nullptr;
  long w = std::strtol(ws.c_str(), &e1, 10), h = std::strtol(hs.c_str(), &e2, 10);
  double scale = std::strtod(ss.c_str(), &e3);
  if (*e1 || *e2 || *e3 || w <= 0 || h <= 0 || w > 100000 || h > 100000 || scale == 0 || !std::isfinite(scale))
    return Fail(path + ": bad PFM header (size or scale)");
  ++pos;  // the single whitespace after the scale
  const size_t need = static_cast<size_t>(w) * h * 4;
  if (bytes.size() < pos + need)
    return Fail(path + ": PFM data truncated (" + std::to_string(bytes.size() - std::min(bytes.size(), pos)) +
                " bytes, expected " + std::to_string(need) + ")");
  cv::Mat1f img(static_cast<int>(h), static_cast<int>(w));
  const bool big_endian = scale > 0;
  for (int r = 0; r < h; ++r) {
    const char* src = bytes.data() + pos + static_cast<size_t>(h - 1 - r) * w * 4;  // bottom row first
    float* dst = img.ptr<float>(r);
    for (int c = 0; c < w; ++c) {
      uint8_t b[4];
      std::memcpy(b, src + 4 * c, 4);
      if (big_endian) std::swap(b[0], b[3]), std::swap(b[1], b[2]);
      std::memcpy(dst + c, b, 4);
    }
  }
  return img;
}

Status WritePfm(const std::string& path, const cv::Mat1f& image) {
  if (image.empty()) return Fail(path + ": refusing to write an empty PFM");
  std::string header = "Pf\n" + std::to_string(image.cols) + " " + std::to_string(image.rows) + "\n-1\n";
  std::string bytes(header.size() + static_cast<size_t>(image.rows) * image.cols * 4, '\0');
  std::memcpy(bytes.data(), header.data(), header.size());
  char* dst = bytes.data() + header.size();
  for (int r = 0; r < image.rows; ++r)  // little-endian host assumed (x86/ARM)
    std::memcpy(dst + static_cast<size_t>(image.rows - 1 - r) * image.cols * 4, image.ptr<float>(r), image.cols * 4);
  return WriteFileAtomic(path, bytes);
}

}  // namespace pomona
