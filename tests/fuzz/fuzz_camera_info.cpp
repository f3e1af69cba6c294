// Feeds the input as the text of a camera_info file to CameraInfo::Parse, the parser behind
// CameraInfo::Load: any of its forms (ROS message dump, camera_calibration file through
// yaml-cpp, OpenCV FileStorage YAML or XML), chosen by the content as for a real file.
#include <cstdint>
#include <string>

#include "pomona/camera_info.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto cam = pomona::CameraInfo::Parse(text, "fuzz/camera_info.yml");
  if (cam.ok()) (void)cam->baseline();
  return 0;
}
