// The paper's hand-held stereo rig, one rectified projection per capture date: the P matrices
// of its published ROS CameraInfo files (camera_info/handheld/*.yml), so that `pomona synth`
// renders the same bytes whether or not those files are anywhere near the binary.
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "pomona/camera_info.h"

namespace pomona {

// (YYYY-MM-DD, rectified camera: K = P[:, :3], R = I, no distortion), sorted by date.
const std::vector<std::pair<std::string, CameraInfo>>& HandheldRig();

}  // namespace pomona
