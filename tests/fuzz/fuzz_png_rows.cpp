// Feeds the input to DecodePngRows, the row-limited PNG reader of a capture's right image: the
// first byte picks how many rows to decode (0-254, 255 = all), the rest is the file.
#include <cstdint>
#include <string>

#include "pipeline/capture/png_rows.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const int rows = data[0] == 255 ? 1 << 30 : int(data[0]);
  const std::string bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  auto img = pomona::DecodePngRows(bytes, rows, "fuzz.png");
  if (img.ok() && !img->empty()) (void)cv::sum(*img);
  return 0;
}
