#include "pomona/camera_info.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "pipeline/capture/camera_info_forms.h"
#include "pipeline/capture/file_util.h"

namespace pomona {
namespace {

std::string List(const double* v, size_t n) {
  std::string s = "[";
  char buf[40];
  for (size_t i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof buf, "%.16g", v[i]);
    s += (i ? ", " : "") + std::string(buf);
  }
  return s + "]";
}

bool Finite(const double* v, size_t n) {
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

// What every form must satisfy, whichever file it came from: a camera Pomona can back-project
// with (a NaN in P would otherwise give a clouds file with no points, a zero baseline infinite
// depths).
Status Check(const CameraInfo& c, const std::string& origin) {
  const std::string pre = origin + ": camera_info ";
  for (auto [name, v] : {std::pair{"width", c.width}, std::pair{"height", c.height}})
    if (v <= 0 || v > 65536) return Fail(pre + name + " " + std::to_string(v) + " is outside 1..65536");
  if (!Finite(c.P.data(), 12)) return Fail(pre + "P holds a NaN or infinite number");
  if (!Finite(c.K.data(), 9)) return Fail(pre + "K holds a NaN or infinite number");
  if (!Finite(c.R.data(), 9)) return Fail(pre + "R holds a NaN or infinite number");
  if (!Finite(c.D.data(), c.D.size())) return Fail(pre + "D holds a NaN or infinite number");
  if (c.P[0] <= 0 || c.P[5] <= 0) return Fail(pre + "P has a non-positive focal length");
  if (c.P[0] > 1e7 || c.P[5] > 1e7 || std::abs(c.P[3]) > 1e9)
    return Fail(pre + "P has an absurd focal length or baseline");
  // K is informational and may be absent (all zero); given, it is a camera matrix.
  const bool has_k = std::any_of(c.K.begin(), c.K.end(), [](double v) { return v != 0; });
  if (has_k && (c.K[0] <= 0 || c.K[4] <= 0)) return Fail(pre + "K has a non-positive focal length");
  if (c.P[3] == 0)
    return Fail(pre + "P has no baseline (P[3] = 0, a left camera's projection): give the right camera's, whose "
                      "P[3] = -f * baseline");
  if (c.P[3] > 0)
    return Fail(pre + "P has a baseline of the wrong sign (P[3] > 0): the right camera's P[3] is -f * baseline");
  return {};
}

}  // namespace

CameraInfo CameraInfo::FromIntrinsics(int width, int height, double f, double cx, double cy, double baseline) {
  return FromProjection(width, height, {f, 0, cx, -f * baseline, 0, f, cy, 0, 0, 0, 1, 0});
}

CameraInfo CameraInfo::FromProjection(int width, int height, const std::array<double, 12>& P) {
  CameraInfo c;
  c.width = width;
  c.height = height;
  c.D = {0, 0, 0, 0, 0};
  c.K = {P[0], P[1], P[2], P[4], P[5], P[6], P[8], P[9], P[10]};
  c.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  c.P = P;
  return c;
}

Result<CameraInfo> CameraInfo::Parse(const std::string& text, const std::string& origin) {
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) return Fail(origin + ": camera_info is empty");
  // A NUL is in no text form; yaml-cpp and FileStorage would each stop at it differently.
  if (text.find('\0') != std::string::npos) return Fail(origin + ": camera_info is not a text file (holds a NUL byte)");
  POMONA_ASSIGN(CameraInfo c, camera_forms::LooksLikeOpenCvStorage(text) ? camera_forms::ParseOpenCvStereo(text, origin)
                                                                           : camera_forms::ParseRos(text, origin));
  POMONA_TRY(Check(c, origin));
  return c;
}

Result<CameraInfo> CameraInfo::Load(const std::string& path) {
  POMONA_ASSIGN(std::string text, ReadTextFile(path));
  return Parse(text, path);
}

std::string CameraInfo::ToYaml() const {
  std::ostringstream o;
  o << "height: " << height << "\nwidth: " << width << "\ndistortion_model: \"" << distortion_model << "\"\n"
    << "D: " << List(D.data(), D.size()) << "\nK: " << List(K.data(), 9) << "\nR: " << List(R.data(), 9)
    << "\nP: " << List(P.data(), 12) << "\nbinning_x: 1\nbinning_y: 1\n";
  return o.str();
}

Status CameraInfo::Save(const std::string& path) const { return WriteFileAtomic(path, ToYaml()); }

}  // namespace pomona
