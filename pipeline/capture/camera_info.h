// Rectified stereo calibration in ROS CameraInfo YAML form (as ../shared/data/camera_info/*.yml).
// Only the rectified projection P matters to Pomona: f = P[0], cx = P[2], cy = P[6],
// baseline = -P[3] / P[0] (metres; the right camera sits at +baseline along the left's x axis).
#pragma once
#include <array>
#include <string>
#include <vector>

#include "runtime/result.h"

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
  // Parses the YAML subset ROS writes: scalar keys and flow lists [a, b, ...] (block lists too).
  // Errors name the file: missing file, no P, P with other than 12 numbers, bad size.
  static Result<CameraInfo> Load(const std::string& path);
  static Result<CameraInfo> Parse(const std::string& text, const std::string& origin);
  std::string ToYaml() const;
  Status Save(const std::string& path) const;  // atomic (temp file + rename)
};

}  // namespace pomona
