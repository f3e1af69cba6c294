// An OpenCV FileStorage stereo calibration as cv::stereoRectify's callers save it (the stereo_calib
// sample and most robot code): P1 and P2, or Q, as !!opencv-matrix entries of a `%YAML:1.0` or
// <opencv_storage> XML file. OpenCV's conventions (calib3d, stereoRectify): for a horizontal pair
// P2 = [f 0 cx2 Tx*f; 0 f cy 0; 0 0 1 0] with Tx = -baseline for a right camera at +x, and
// Q = [1 0 0 -cx1; 0 1 0 -cy; 0 0 0 f; 0 0 -1/Tx (cx1-cx2)/Tx]. The file has no image size
// unless its writer added one: image_width and image_height, or imageSize ([w, h], as
// cv::FileStorage writes a cv::Size); without it the file is refused, since a size guessed from
// the images would hide a calibration made at another resolution.
#include <opencv2/core.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <vector>

#include "pipeline/capture/camera_info_forms.h"

namespace pomona::camera_forms {
namespace {

struct Mat {
  int rows = 0, cols = 0;
  std::vector<double> v;
  double operator()(int r, int c) const { return v[r * cols + c]; }
};

class Reader {
 public:
  Reader(const cv::FileNode& root, const std::string& origin) : root_(root), origin_(origin) {}

  Error Bad(const std::string& what) const { return Fail(origin_ + ": camera_info " + what); }

  bool Has(const char* key) const { return !root_[key].empty() && !root_[key].isNone(); }

  static std::optional<double> Num(const cv::FileNode& n) {
    if (n.isInt()) return static_cast<double>(static_cast<int>(n));
    if (n.isReal()) return static_cast<double>(n);
    return std::nullopt;
  }

  Result<int> Int(const cv::FileNode& n, const std::string& key, int max) const {
    auto v = Num(n);
    if (!v || *v != std::floor(*v)) return Bad(key + " is not an integer");
    if (*v <= 0 || *v > max) return Bad(key + " " + std::to_string(static_cast<long long>(*v)) + " is outside 1.." + std::to_string(max));
    return static_cast<int>(*v);
  }

  // An !!opencv-matrix read here rather than by cv::read, which allocates rows x cols before it
  // looks at the data (a forged 100000x100000 header would ask for 80 GB).
  Result<Mat> Matrix(const char* key, int rows, int cols) const {
    const cv::FileNode n = root_[key];
    const std::string k = key;
    if (!n.isMap() || n["rows"].empty() || n["cols"].empty() || !n["data"].isSeq())
      return Bad(k + " is not a matrix (!!opencv-matrix with rows, cols, dt, data)");
    if (n["dt"].isString() && n["dt"].string() != "d" && n["dt"].string() != "f")
      return Bad(k + " has element type '" + n["dt"].string() + "', expected d or f");
    Mat m;
    POMONA_ASSIGN(m.rows, Int(n["rows"], k + " rows", 1 << 16));
    POMONA_ASSIGN(m.cols, Int(n["cols"], k + " cols", 1 << 16));
    const cv::FileNode data = n["data"];
    if (static_cast<size_t>(m.rows) * m.cols != data.size())
      return Bad(k + " is " + std::to_string(m.rows) + "x" + std::to_string(m.cols) + " but its data holds " +
                 std::to_string(data.size()) + " numbers");
    if (m.rows != rows || m.cols != cols)
      return Bad(k + " is " + std::to_string(m.rows) + "x" + std::to_string(m.cols) + ", expected " +
                 std::to_string(rows) + "x" + std::to_string(cols));
    for (const auto& e : data) {
      auto v = Num(e);
      if (!v) return Bad(k + " data is not a list of numbers");
      if (!std::isfinite(*v)) return Bad(k + " holds a NaN or infinite number");
      m.v.push_back(*v);
    }
    return m;
  }

  Result<std::pair<int, int>> Size() const {
    if (Has("image_width") || Has("image_height")) {
      POMONA_ASSIGN(int w, Int(root_["image_width"], "image_width", 65536));
      POMONA_ASSIGN(int h, Int(root_["image_height"], "image_height", 65536));
      return std::pair{w, h};
    }
    for (const char* key : {"imageSize", "image_size"}) {
      if (!Has(key)) continue;
      const cv::FileNode n = root_[key];
      if (!n.isSeq() || n.size() != 2) return Bad(std::string(key) + " is not [width, height]");
      POMONA_ASSIGN(int w, Int(n[0], std::string(key) + " width", 65536));
      POMONA_ASSIGN(int h, Int(n[1], std::string(key) + " height", 65536));
      return std::pair{w, h};
    }
    return Bad("has no image size (add image_width and image_height, or imageSize: [w, h])");
  }

 private:
  cv::FileNode root_;
  std::string origin_;
};

Result<CameraInfo> Read(const Reader& in) {
  std::array<double, 12> P{};
  const double tol = 1e-6;  // of cx, for "equal" principal points
  if (in.Has("P1") || in.Has("P2")) {
    if (!in.Has("P1")) return in.Bad("has P2 but no P1 (the left camera's rectified projection)");
    if (!in.Has("P2")) return in.Bad("has P1 but no P2 (the right camera's rectified projection, which gives the baseline)");
    POMONA_ASSIGN(Mat P1, in.Matrix("P1", 3, 4));
    POMONA_ASSIGN(Mat P2, in.Matrix("P2", 3, 4));
    if (P1(0, 3) != 0 || P1(1, 3) != 0) return in.Bad("P1 has a translation: P1 must be the first (left) camera's");
    if (P2(1, 3) != 0) return in.Bad("P2 is a vertical stereo pair (P2[1][3] is not 0); Pomona needs a horizontal one");
    if (std::abs(P2(0, 2) - P1(0, 2)) > tol * std::max(1.0, std::abs(P1(0, 2))))
      return in.Bad("P1 and P2 have different cx (rectified without CALIB_ZERO_DISPARITY); Pomona needs equal ones");
    if (P2(0, 3) == 0) return in.Bad("P2[0][3] is 0: no baseline");
    if (P2(0, 3) > 0) return in.Bad("P2[0][3] is positive: the second camera must sit at +x of the first (P2[0][3] = -f * baseline)");
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) P[r * 4 + c] = P1(r, c);
    P[3] = P2(0, 3);
  } else if (in.Has("Q")) {
    POMONA_ASSIGN(Mat Q, in.Matrix("Q", 4, 4));
    if (Q(3, 2) == 0) return in.Bad("Q[3][2] is 0: no baseline");
    if (Q(3, 2) < 0) return in.Bad("Q[3][2] is negative: the second camera must sit at +x of the first (Q[3][2] = 1 / baseline)");
    if (std::abs(Q(3, 3)) * std::abs(1 / Q(3, 2)) > tol * std::max(1.0, std::abs(Q(0, 3))))
      return in.Bad("Q[3][3] is not 0: the cameras have different cx (rectified without CALIB_ZERO_DISPARITY)");
    const double f = Q(2, 3), cx = -Q(0, 3), cy = -Q(1, 3), baseline = 1 / Q(3, 2);
    P = {f, 0, cx, -f * baseline, 0, f, cy, 0, 0, 0, 1, 0};
  } else {
    return in.Bad("has neither P1 and P2 nor Q (cv::stereoRectify output)");
  }
  POMONA_ASSIGN(auto size, in.Size());
  CameraInfo c = CameraInfo::FromProjection(size.first, size.second, P);
  if (in.Has("R1")) {
    POMONA_ASSIGN(Mat R1, in.Matrix("R1", 3, 3));
    std::copy(R1.v.begin(), R1.v.end(), c.R.begin());
  }
  for (const char* key : {"M1", "K1", "cameraMatrix1"}) {
    if (!in.Has(key)) continue;
    POMONA_ASSIGN(Mat K, in.Matrix(key, 3, 3));
    std::copy(K.v.begin(), K.v.end(), c.K.begin());
    break;
  }
  return c;
}

std::string OneLine(std::string s) {
  for (char& ch : s)
    if (ch == '\n' || ch == '\r') ch = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

}  // namespace

bool LooksLikeOpenCvStorage(const std::string& text) {
  size_t i = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;
  while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
  if (text.compare(i, 6, "%YAML:") == 0) return true;
  return i < text.size() && text[i] == '<' && text.find("<opencv_storage>") != std::string::npos;
}

Result<CameraInfo> ParseOpenCvStereo(const std::string& text, const std::string& origin) {
  try {
    cv::FileStorage fs;
    if (!fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY) || !fs.isOpened())
      return Fail(origin + ": camera_info is not a readable OpenCV FileStorage file");
    if (!fs.root().isMap()) return Fail(origin + ": camera_info is an OpenCV FileStorage file without named entries");
    return Read(Reader(fs.root(), origin));
  } catch (const cv::Exception& e) {
    // OpenCV's parsers put the function name in err and "(line): message" in func.
    std::string why = e.err;
    if (e.code == cv::Error::StsParseError && e.func.size() > 4 && e.func[0] == '(') {
      const size_t close = e.func.find("): ");
      if (close != std::string::npos) why = "line " + e.func.substr(1, close - 1) + ": " + e.func.substr(close + 3);
    }
    return Fail(origin + ": camera_info is not a readable OpenCV FileStorage file (" + OneLine(why) + ")");
  } catch (const std::exception& e) {
    // OpenCV's parser lets standard exceptions through on some malformed input (a length_error
    // from a string it sizes from the file, found by fuzz_camera_info).
    return Fail(origin + ": camera_info is not a readable OpenCV FileStorage file (" + OneLine(e.what()) + ")");
  }
}

}  // namespace pomona::camera_forms
