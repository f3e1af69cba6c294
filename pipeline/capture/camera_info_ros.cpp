// The two ROS forms of a camera's calibration, read with yaml-cpp: the message dump
// (`P: [...]`, as `rostopic echo` prints a sensor_msgs/CameraInfo) and the calibration file
// that camera_calibration and camera_info_manager write (`projection_matrix: {rows, cols, data}`).
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <vector>

#include "pipeline/capture/camera_info_forms.h"

namespace pomona::camera_forms {
namespace {

// A YAML scalar as a number. strtod rather than yaml-cpp's conversion so that "nan" and "inf"
// (as Python writes them) are read and then refused by the finiteness check with a clear
// message, like YAML's own .nan and .inf.
bool Number(const YAML::Node& n, double* out) {
  if (!n.IsScalar()) return false;
  const std::string& s = n.Scalar();
  if (s == ".nan" || s == ".NaN" || s == ".NAN") return *out = NAN, true;
  if (s == ".inf" || s == ".Inf" || s == ".INF" || s == "+.inf") return *out = INFINITY, true;
  if (s == "-.inf" || s == "-.Inf" || s == "-.INF") return *out = -INFINITY, true;
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size();
}

class Reader {
 public:
  Reader(const YAML::Node& root, const std::string& origin) : root_(root), origin_(origin) {}

  Error Bad(const std::string& what) const { return Fail(origin_ + ": camera_info " + what); }

  // A flow or block list of numbers; want = 0 takes any length.
  Status List(const YAML::Node& n, const std::string& key, size_t want, std::vector<double>* out) const {
    if (!n.IsSequence()) return Bad(key + " is not a list of numbers");
    out->clear();
    for (const auto& item : n) {
      double v;
      if (!Number(item, &v)) return Bad(key + " is not a list of numbers");
      out->push_back(v);
    }
    if (want && out->size() != want)
      return Bad(key + " has " + std::to_string(out->size()) + " numbers, expected " + std::to_string(want));
    return {};
  }

  // A {rows, cols, data} matrix of the calibration-file form; cols = 0 takes any column count.
  Status Matrix(const std::string& key, int rows, int cols, std::vector<double>* out) const {
    const YAML::Node n = root_[key];
    if (!n.IsMap()) return Bad(key + " is not a matrix (rows, cols, data)");
    POMONA_ASSIGN(int r, Int(n["rows"], key + " rows", 1 << 16));
    POMONA_ASSIGN(int c, Int(n["cols"], key + " cols", 1 << 16));
    if (!n["data"]) return Bad(key + " has no data");
    POMONA_TRY(List(n["data"], key + " data", 0, out));
    if (static_cast<size_t>(r) * c != out->size())
      return Bad(key + " is " + std::to_string(r) + "x" + std::to_string(c) + " but its data holds " +
                 std::to_string(out->size()) + " numbers");
    if (r != rows || (cols && c != cols))
      return Bad(key + " is " + std::to_string(r) + "x" + std::to_string(c) + ", expected " + std::to_string(rows) +
                 "x" + (cols ? std::to_string(cols) : "N"));
    return {};
  }

  Result<int> Int(const YAML::Node& n, const std::string& key, long max) const {
    if (!n) return Bad("has no " + key);
    double v;
    if (!Number(n, &v) || v != std::floor(v)) return Bad(key + " is not an integer");
    if (v <= 0 || v > max) return Bad(key + " " + n.Scalar() + " is outside 1.." + std::to_string(max));
    return static_cast<int>(v);
  }

  Result<std::string> Text(const std::string& key) const {
    const YAML::Node n = root_[key];
    if (!n.IsScalar()) return Bad(key + " is not a string");
    return n.Scalar();
  }

  const YAML::Node& root() const { return root_; }

 private:
  YAML::Node root_;
  std::string origin_;
};

template <size_t N>
void Copy(const std::vector<double>& v, std::array<double, N>* dst) {
  std::copy(v.begin(), v.end(), dst->begin());
}

Result<CameraInfo> Message(const Reader& in) {
  CameraInfo c;
  std::vector<double> v;
  const YAML::Node& root = in.root();
  if (!root["P"] || root["P"].IsNull()) return in.Bad("has no P (rectified projection matrix)");
  POMONA_TRY(in.List(root["P"], "P", 12, &v));
  Copy(v, &c.P);
  for (auto [key, dst] : {std::pair{"K", &c.K}, std::pair{"R", &c.R}}) {
    if (!root[key] || root[key].IsNull()) continue;
    POMONA_TRY(in.List(root[key], key, 9, &v));
    Copy(v, dst);
  }
  if (root["D"] && !root["D"].IsNull()) POMONA_TRY(in.List(root["D"], "D", 0, &c.D));
  if (root["distortion_model"]) {
    POMONA_ASSIGN(c.distortion_model, in.Text("distortion_model"));
  }
  POMONA_ASSIGN(c.width, in.Int(root["width"], "width", 65536));
  POMONA_ASSIGN(c.height, in.Int(root["height"], "height", 65536));
  return c;
}

Result<CameraInfo> CalibrationFile(const Reader& in) {
  CameraInfo c;
  std::vector<double> v;
  const YAML::Node& root = in.root();
  POMONA_TRY(in.Matrix("projection_matrix", 3, 4, &v));
  Copy(v, &c.P);
  if (root["camera_matrix"]) {
    POMONA_TRY(in.Matrix("camera_matrix", 3, 3, &v));
    Copy(v, &c.K);
  }
  if (root["rectification_matrix"]) {
    POMONA_TRY(in.Matrix("rectification_matrix", 3, 3, &v));
    Copy(v, &c.R);
  }
  if (root["distortion_coefficients"]) POMONA_TRY(in.Matrix("distortion_coefficients", 1, 0, &c.D));
  if (root["distortion_model"]) {
    POMONA_ASSIGN(c.distortion_model, in.Text("distortion_model"));
  }
  POMONA_ASSIGN(c.width, in.Int(root["image_width"], "image_width", 65536));
  POMONA_ASSIGN(c.height, in.Int(root["image_height"], "image_height", 65536));
  return c;
}

}  // namespace

Result<CameraInfo> ParseRos(const std::string& text, const std::string& origin) {
  try {
    const YAML::Node root = YAML::Load(text);
    if (root.IsNull()) return Fail(origin + ": camera_info is empty");
    if (!root.IsMap()) return Fail(origin + ": camera_info is not a YAML mapping of keys");
    const Reader in(root, origin);
    return root["projection_matrix"] ? CalibrationFile(in) : Message(in);
  } catch (const YAML::Exception& e) {
    // The line (1-based) and the parser's message; e.what() would repeat the mark.
    const std::string where = e.mark.is_null() ? "" : "line " + std::to_string(e.mark.line + 1) + ": ";
    return Fail(origin + ": camera_info is not valid YAML (" + where + e.msg + ")");
  } catch (const std::exception& e) {
    return Fail(origin + ": camera_info is not readable YAML (" + std::string(e.what()) + ")");
  }
}

}  // namespace pomona::camera_forms
