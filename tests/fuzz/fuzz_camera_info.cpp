// Feeds the input as the text of a ROS CameraInfo YAML file (camera_info.yml) to
// CameraInfo::Parse, the parser behind CameraInfo::Load.
#include <cstdint>
#include <string>

#include "pipeline/capture/camera_info.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto cam = pomona::CameraInfo::Parse(text, "fuzz/camera_info.yml");
  if (cam.ok()) (void)cam->baseline();
  return 0;
}
