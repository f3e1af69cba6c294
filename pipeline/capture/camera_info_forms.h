// The readers behind CameraInfo::Parse, one per file form (camera_info.h). Each returns the
// camera as its file gives it; CameraInfo::Parse then applies the checks common to every form.
#pragma once
#include <string>

#include "pomona/camera_info.h"
#include "runtime/result.h"

namespace pomona::camera_forms {

// A ROS file through yaml-cpp: the calibration-file form when it has `projection_matrix`,
// else the message form.
Result<CameraInfo> ParseRos(const std::string& text, const std::string& origin);
// An OpenCV FileStorage stereo calibration (YAML or XML) through cv::FileStorage.
Result<CameraInfo> ParseOpenCvStereo(const std::string& text, const std::string& origin);
// True when the text is one cv::FileStorage wrote (`%YAML:1.0` first, or an <opencv_storage>).
bool LooksLikeOpenCvStorage(const std::string& text);

}  // namespace pomona::camera_forms
