// CameraInfo: a rectified stereo rig's intrinsics and baseline, read from ROS camera_info YAML,
// OpenCV FileStorage or Pomona's own camera_info.yml.
#pragma once
#include "pipeline/capture/camera_info.h"
