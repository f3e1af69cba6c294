#include "pipeline/capture/camera_info.h"

#include <cmath>

#include <cctype>
#include <cstdio>
#include <map>
#include <sstream>

#include "pipeline/capture/file_util.h"

namespace pomona {
namespace {

std::string Trim(const std::string& s) {
  size_t a = s.find_first_not_of(" \t\r\n"), b = s.find_last_not_of(" \t\r\n");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

// Top-level keys of the YAML subset ROS writes. A value is the rest of the line; a flow list
// may continue over lines until its ']'; a block list ("- x" lines) follows an empty value.
std::map<std::string, std::string> TopLevel(const std::string& text) {
  std::map<std::string, std::string> out;
  std::istringstream in(text);
  std::string line, key;
  while (std::getline(in, line)) {
    if (auto h = line.find('#'); h != std::string::npos) line.resize(h);
    if (Trim(line).empty()) continue;
    const bool indented = std::isspace(static_cast<unsigned char>(line[0]));
    const std::string t = Trim(line);
    if (indented || t[0] == '-') {
      // Continuation of the current key (block list item or wrapped flow list).
      if (!key.empty() && (t[0] == '-' || out[key].find('[') != std::string::npos)) {
        out[key] += (t[0] == '-' ? "," + t.substr(1) : " " + t);
      }
      continue;
    }
    auto c = t.find(':');
    if (c == std::string::npos) continue;
    key = Trim(t.substr(0, c));
    out[key] = Trim(t.substr(c + 1));
  }
  return out;
}

bool ParseNumbers(std::string v, std::vector<double>* nums) {
  for (char& ch : v)
    if (ch == '[' || ch == ']' || ch == ',') ch = ' ';
  std::istringstream in(v);
  std::string tok;
  while (in >> tok) {
    char* end = nullptr;
    double d = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != 0) return false;
    nums->push_back(d);
  }
  return true;
}

std::string List(const double* v, size_t n) {
  std::string s = "[";
  char buf[40];
  for (size_t i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof buf, "%.16g", v[i]);
    s += (i ? ", " : "") + std::string(buf);
  }
  return s + "]";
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
  auto kv = TopLevel(text);
  CameraInfo c;
  auto get_list = [&](const char* key, size_t want, double* dst, bool required) -> Status {
    auto it = kv.find(key);
    if (it == kv.end() || it->second.empty()) {
      if (required) return Fail(origin + ": camera_info has no " + key + " (rectified projection matrix)");
      return {};
    }
    std::vector<double> nums;
    if (!ParseNumbers(it->second, &nums)) return Fail(origin + ": camera_info " + key + " is not a list of numbers");
    if (want && nums.size() != want)
      return Fail(origin + ": camera_info " + key + " has " + std::to_string(nums.size()) + " numbers, expected " +
                  std::to_string(want));
    for (double v : nums)
      if (!std::isfinite(v)) return Fail(origin + ": camera_info " + key + " holds a NaN or infinite number");
    std::copy(nums.begin(), nums.end(), dst);
    return {};
  };
  POMONA_TRY(get_list("P", 12, c.P.data(), true));
  POMONA_TRY(get_list("K", 9, c.K.data(), false));
  POMONA_TRY(get_list("R", 9, c.R.data(), false));
  if (auto it = kv.find("D"); it != kv.end() && !ParseNumbers(it->second, &c.D))
    return Fail(origin + ": camera_info D is not a list of numbers");
  if (auto it = kv.find("distortion_model"); it != kv.end()) {
    std::string m = it->second;
    if (m.size() >= 2 && m.front() == '"' && m.back() == '"') m = m.substr(1, m.size() - 2);
    c.distortion_model = m;
  }
  for (auto [key, dst] : {std::pair{"width", &c.width}, std::pair{"height", &c.height}}) {
    auto it = kv.find(key);
    if (it == kv.end()) return Fail(origin + ": camera_info has no " + key);
    char* end = nullptr;
    long v = std::strtol(it->second.c_str(), &end, 10);
    if (end == it->second.c_str() || v <= 0 || v > 100000) return Fail(origin + ": camera_info " + key + " is not a positive integer");
    *dst = static_cast<int>(v);
  }
  if (c.P[0] <= 0 || c.P[5] <= 0) return Fail(origin + ": camera_info P has a non-positive focal length");
  if (c.P[0] > 1e7 || c.P[5] > 1e7 || std::abs(c.P[3]) > 1e9)
    return Fail(origin + ": camera_info P has an absurd focal length or baseline");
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
