// Rectified stereo calibration. Only the rectified projection P matters to Pomona: f = P[0],
// cx = P[2], cy = P[6], baseline = -P[3] / P[0] (metres; the right camera sits at +baseline
// along the left's x axis). Load reads three forms, told apart by their content:
//   - a ROS CameraInfo message dump (`K: [...]`, `P: [...]`, as ../shared/data/camera_info/*.yml
//     and as Save writes it);
//   - a ROS calibration file as camera_calibration and camera_info_manager write it
//     (`projection_matrix:` with rows, cols, data; image_width, image_height, ...);
//   - an OpenCV FileStorage stereo calibration, YAML (`%YAML:1.0`) or XML (`<opencv_storage>`),
//     holding cv::stereoRectify's P1 and P2 (or Q) and the image size.
// Both ROS forms describe one camera: a stereo rig's file is the right camera's, whose P[3] is
// -f * baseline (the left camera's has P[3] = 0 and is refused).
#pragma once
#include <array>
#include <string>
#include <vector>

#include "pomona/status.h"

namespace pomona {

struct CameraInfo {
  int width = 0;
  int height = 0;
  std::string distortion_model = "plumb_bob";
  std::vector<double> D;          // distortion of the raw image (unused: images are rectified)
  std::array<double, 9> K{};      // raw intrinsics (informational)
  std::array<double, 9> R{};      // rectification rotation (informational)
  std::array<double, 12> P{};     // rectified projection, row-major 3x4

  double f() const { return P[0]; }
  double cx() const { return P[2]; }
  double cy() const { return P[6]; }
  double baseline() const { return P[0] != 0 ? -P[3] / P[0] : 0.0; }

  // A rectified camera with K = P[:, :3], R = I, no distortion.
  static CameraInfo FromIntrinsics(int width, int height, double f, double cx, double cy, double baseline);
  // The same from a rectified projection P taken as it is (P[3] kept bit for bit).
  static CameraInfo FromProjection(int width, int height, const std::array<double, 12>& P);
  // Reads any of the three forms above. Errors are one line naming the file: missing, empty or
  // unparsable file, no P, a matrix of the wrong size or type, NaN or infinite numbers, a
  // non-positive focal length, a zero or wrong-signed baseline, a size outside 1..65536.
  static Result<CameraInfo> Load(const std::string& path);
  static Result<CameraInfo> Parse(const std::string& text, const std::string& origin);
  std::string ToYaml() const;                  // the message form
  Status Save(const std::string& path) const;  // atomic (temp file + rename)
};

}  // namespace pomona
