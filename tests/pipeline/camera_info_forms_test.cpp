// The three camera_info forms (camera_info.h), each written the way its tool writes it: the ROS
// message dump (CameraInfo::Save), camera_calibration's ost.yaml (text exactly as its calibrator
// formats it), and cv::FileStorage YAML and XML from cv::stereoRectify on a made-up rig. Each bad
// input is one line naming the file; `pomona extract` gives the same clouds from each form.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <random>
#include <sstream>
#include <tuple>

#include "pomona/capture.h"
#include "tests/cli_run.h"
#include "tests/harness.h"

namespace pomona::test {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& tag) { return test::TempDir("pomona_caminfo_", tag); }

// One line, naming the file.
void ExpectOneLineError(const Result<CameraInfo>& r, const std::string& file, const std::string& want) {
  ASSERT_FALSE(r.ok()) << file << " was accepted";
  EXPECT_NE(r.error().find(file + ": camera_info"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find(want), std::string::npos) << r.error();
  EXPECT_EQ(r.error().find('\n'), std::string::npos) << r.error();
}

// numpy.array2string(x, precision=p, suppress_small=True, separator=", ") of a row-major matrix
// as camera_calibration's format_mat prints it: every number "%.pf" with its trailing zeros
// turned into spaces, right-aligned to one width, rows continued on lines indented 8 spaces.
std::string FormatMat(const std::vector<double>& v, int cols, int precision) {
  std::vector<std::string> s;
  size_t width = 0;
  for (double x : v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", precision, x);
    std::string t = buf;
    size_t keep = t.find_last_not_of('0');
    if (t[keep] != '.') ++keep;
    else ++keep;  // "0." keeps its point
    t = t.substr(0, keep) + std::string(t.size() - keep, ' ');
    width = std::max(width, t.size());
    s.push_back(t);
  }
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) {
    out += std::string(width - s[i].size(), ' ') + s[i];
    if (i + 1 < s.size()) out += (i + 1) % cols == 0 ? ",\n        " : ", ";
  }
  return out + "]\n";
}

struct Rig {
  int width, height;
  double f, cx, cy, baseline;
};

Rig RandomRig(uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  Rig r;
  r.width = 640 + 2 * static_cast<int>(u(rng) * 400);
  r.height = 480 + 2 * static_cast<int>(u(rng) * 300);
  r.f = 900 + 900 * u(rng);
  r.cx = r.width / 2.0 + 40 * (u(rng) - 0.5);
  r.cy = r.height / 2.0 + 40 * (u(rng) - 0.5);
  r.baseline = 0.04 + 0.08 * u(rng);
  return r;
}

// ost.yaml of one camera of a stereo pair as camera_calibration's StereoCalibrator writes it
// (calibrator.py, yaml()); `right` gives the right camera's, whose P[3] is -f * baseline.
std::string OstYaml(const Rig& r, bool right) {
  const std::vector<double> K = {r.f * 1.013, 0, r.cx + 3.1, 0, r.f * 1.016, r.cy - 2.4, 0, 0, 1};
  const std::vector<double> D = {-0.2915072355, 0.1322087071, 0.0019172457, -0.0011613567, 0.0};
  const std::vector<double> R = {0.9999967669, 0.0007104414, -0.0024416226, -0.0007052423, 0.9999974838,
                                 0.0021295413, 0.0024431294, -0.0021278125, 0.9999947518};
  const std::vector<double> P = {r.f, 0, r.cx, right ? -r.f * r.baseline : 0.0, 0, r.f, r.cy, 0, 0, 0, 1, 0};
  std::ostringstream o;
  char buf[32];
  o << "image_width: " << r.width << "\nimage_height: " << r.height << "\ncamera_name: narrow_stereo/"
    << (right ? "right" : "left") << "\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: " << FormatMat(K, 3, 5)
    << "distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [";
  for (size_t i = 0; i < D.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%8f", D[i]);
    o << (i ? ", " : "") << buf;
  }
  o << "]\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: " << FormatMat(R, 3, 8)
    << "projection_matrix:\n  rows: 3\n  cols: 4\n  data: " << FormatMat(P, 4, 5) << "\n";
  return o.str();
}

double Rounded(double v, int precision) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", precision, v);
  return std::strtod(buf, nullptr);
}

TEST(CameraInfoForms, ReadsCameraCalibrationOstYaml) {
  const uint64_t seed = FreshSeed();
  const Rig r = RandomRig(seed);
  const std::string dir = TempDir("ost");
  WriteText(dir + "/right.yaml", OstYaml(r, true));
  auto c = CameraInfo::Load(dir + "/right.yaml");
  ASSERT_TRUE(c.ok()) << c.error() << "\nseed " << seed << "\n" << OstYaml(r, true);
  EXPECT_EQ(c->width, r.width);
  EXPECT_EQ(c->height, r.height);
  // The file holds 5 decimals: the numbers are those, exactly.
  EXPECT_EQ(c->f(), Rounded(r.f, 5));
  EXPECT_EQ(c->cx(), Rounded(r.cx, 5));
  EXPECT_EQ(c->cy(), Rounded(r.cy, 5));
  EXPECT_EQ(c->P[3], Rounded(-r.f * r.baseline, 5));
  EXPECT_NEAR(c->baseline(), r.baseline, 1e-7);
  EXPECT_EQ(c->K[0], Rounded(r.f * 1.013, 5));
  EXPECT_EQ(c->R[1], 0.00071044);
  EXPECT_EQ(c->distortion_model, "plumb_bob");
  ASSERT_EQ(c->D.size(), 5u);
  EXPECT_EQ(c->D[0], -0.291507);
  // The left camera's file has P[3] = 0: no baseline, refused with a pointer to the right one.
  WriteText(dir + "/left.yaml", OstYaml(r, false));
  ExpectOneLineError(CameraInfo::Load(dir + "/left.yaml"), "left.yaml", "give the right camera's");
  // Saved again, it is the message form, and reads back the same.
  ASSERT_TRUE(c->Save(dir + "/msg.yml").ok());
  auto again = CameraInfo::Load(dir + "/msg.yml");
  ASSERT_TRUE(again.ok()) << again.error();
  EXPECT_EQ(again->P, c->P);
  EXPECT_EQ(again->K, c->K);
  fs::remove_all(dir);
}

TEST(CameraInfoForms, MessageFormAndSaveUnchanged) {
  // CameraInfo::Save's bytes, as before yaml-cpp (datasets on disk hold them).
  const auto c = CameraInfo::FromIntrinsics(64, 48, 100.0, 31.5, 23.5, 0.06);
  EXPECT_EQ(c.ToYaml(),
            "height: 48\nwidth: 64\ndistortion_model: \"plumb_bob\"\nD: [0, 0, 0, 0, 0]\n"
            "K: [100, 0, 31.5, 0, 100, 23.5, 0, 0, 1]\nR: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
            "P: [100, 0, 31.5, -6, 0, 100, 23.5, 0, 0, 0, 1, 0]\nbinning_x: 1\nbinning_y: 1\n");
  // A rostopic echo dump: header and roi blocks, a block list, a wrapped flow list, comments.
  const std::string dump =
      "header: \n  seq: 4804\n  stamp: \n    secs: 1621364063\n    nsecs:  10250832\n  frame_id: \"camera\"\n"
      "height: 1080\nwidth: 1440\ndistortion_model: \"plumb_bob\"\nD:\n- -0.29\n- 0.13\n- 0.0\n"
      "K: [1765.9, 0.0, 761.5, 0.0, 1767.8, 473.4, 0.0, 0.0, 1.0]\nR: [1, 0, 0,\n    0, 1, 0,\n    0, 0, 1]\n"
      "P: [1739.841467996796, 0.0, 790.8899154663086, -104.7332943357971, 0.0, 1739.841467996796, "
      "459.0037231445312, 0.0, 0.0, 0.0, 1.0, 0.0]  # rectified\nbinning_x: 1\nroi: \n  x_offset: 0\n"
      "  do_rectify: False\n";
  auto d = CameraInfo::Parse(dump, "dump.yml");
  ASSERT_TRUE(d.ok()) << d.error();
  EXPECT_EQ(d->width, 1440);
  EXPECT_EQ(d->height, 1080);
  EXPECT_EQ(d->P[3], -104.7332943357971);
  EXPECT_EQ(d->D, (std::vector<double>{-0.29, 0.13, 0.0}));
  EXPECT_EQ(d->R[4], 1.0);
}

TEST(CameraInfoForms, RosFormsRejectBadInput) {
  const std::string dir = TempDir("rosbad");
  const Rig r = RandomRig(FreshSeed());
  const std::string ost = OstYaml(r, true);
  auto replace = [](std::string s, const std::string& a, const std::string& b) {
    const size_t at = s.find(a);
    EXPECT_NE(at, std::string::npos) << a;
    return at == std::string::npos ? s : s.replace(at, a.size(), b);
  };
  const std::string msg = "height: 1080\nwidth: 1440\nP: [1701, 0, 728, -101, 0, 1701, 488, 0, 0, 0, 1, 0]\n";
  ASSERT_TRUE(CameraInfo::Parse(msg, "ok.yml").ok());
  const std::string p_at = "projection_matrix:\n  rows: 3\n  cols: 4\n";
  for (const auto& [name, text, want] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"empty.yaml", "", "is empty"},
           {"blank.yaml", "\n  \n", "is empty"},
           {"garbage.yaml", std::string("\x7f" "ELF\x01\x01\x01\x00\x00 [[{", 13), "not a text file"},
           {"notyaml.yaml", "P: [1, 2\nwidth: {", "is not valid YAML (line"},
           {"scalar.yaml", "just some words", "not a YAML mapping"},
           {"truncated.yaml", ost.substr(0, ost.find("projection_matrix:") + 60), "is not valid YAML"},
           {"short.yaml", replace(ost, p_at, "projection_matrix:\n  rows: 3\n  cols: 3\n"), "is 3x3 but its data holds 12"},
           {"shape.yaml", replace(ost, p_at, "projection_matrix:\n  rows: 2\n  cols: 6\n"), "is 2x6, expected 3x4"},
           {"rows.yaml", replace(ost, p_at, "projection_matrix:\n  rows: three\n  cols: 4\n"), "projection_matrix rows is not an integer"},
           {"nodata.yaml", replace(ost, "  data: [", "  dat: ["), "camera_matrix has no data"},
           {"type.yaml", replace(ost, p_at, "projection_matrix: [1, 2]\nold:\n" + p_at.substr(19)), "is not a matrix"},
           {"words.yaml", replace(ost, "  data: [", "  data: [x"), "camera_matrix data is not a list of numbers"},
           {"p13.yaml", replace(ost, p_at + "  data: [", p_at + "  data: [.nan, "), "is 3x4 but its data holds 13"},
           {"nanP.yaml", replace(ost, p_at + "  data: [", p_at + "  data: [nan, 0, 0, -50, 0, 1000, 0, 0, 0, 0, 1, 0]\n  old: ["), "P holds a NaN"},
           {"nanK.yaml", replace(ost, "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [", "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [inf, 0, 0, 0, 1, 0, 0, 0, 1]\n  old: ["), "K holds a NaN"},
           {"width0.yaml", replace(ost, "image_width: " + std::to_string(r.width), "image_width: 0"), "image_width 0 is outside 1..65536"},
           {"widthbig.yaml", replace(ost, "image_width: " + std::to_string(r.width), "image_width: 70000"), "image_width 70000 is outside 1..65536"},
           {"nowidth.yaml", replace(ost, "image_width: " + std::to_string(r.width) + "\n", ""), "has no image_width"},
           {"msg_zero_f.yml", replace(msg, "[1701, 0", "[0, 0"), "P has a non-positive focal length"},
           {"msg_neg_fy.yml", replace(msg, "0, 1701, 488", "0, -1701, 488"), "P has a non-positive focal length"},
           {"msg_nan.yml", replace(msg, "[1701, 0", "[NaN, 0"), "P holds a NaN"},
           {"msg_inf.yml", replace(msg, "-101", "-.inf"), "P holds a NaN"},
           {"msg_left.yml", replace(msg, "-101", "0"), "P has no baseline"},
           {"msg_sign.yml", replace(msg, "-101", "101"), "baseline of the wrong sign"},
           {"msg_height.yml", replace(msg, "height: 1080", "height: -3"), "height -3 is outside 1..65536"},
           {"msg_heightw.yml", replace(msg, "height: 1080", "height: [1080]"), "height is not an integer"},
           {"msg_p11.yml", replace(msg, ", 0]", "]"), "P has 11 numbers, expected 12"},
           {"msg_pmap.yml", replace(msg, "P: [1701, 0, 728, -101, 0, 1701, 488, 0, 0, 0, 1, 0]", "P: {a: 1}"), "P is not a list of numbers"},
           {"msg_k0.yml", msg + "K: [0, 0, 0, 0, 0, 0, 0, 0, 1]\n", "K has a non-positive focal length"},
           {"msg_noP.yml", "height: 1080\nwidth: 1440\n", "has no P"}}) {
    SCOPED_TRACE(name);
    WriteText(dir + "/" + name, text);
    ExpectOneLineError(CameraInfo::Load(dir + "/" + name), name, want);
  }
  fs::remove_all(dir);
}

// A made-up rig: two cameras with their own intrinsics, the right one ~baseline along +x,
// slightly turned; cv::stereoRectify with CALIB_ZERO_DISPARITY, as robot code calls it.
struct Rectified {
  cv::Size size;
  cv::Mat K1, K2, D1, D2, R, T, R1, R2, P1, P2, Q;
  double baseline;
};

Rectified MakeRig(uint64_t seed, const cv::Vec3d& direction = {1, 0, 0}) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  Rectified r;
  r.size = cv::Size(1440, 1080);
  const double f = 1700 + 50 * u(rng);
  r.K1 = (cv::Mat_<double>(3, 3) << f, 0, 720 + 30 * u(rng), 0, f * (1 + 0.002 * u(rng)), 540 + 30 * u(rng), 0, 0, 1);
  r.K2 = (cv::Mat_<double>(3, 3) << f * (1 + 0.01 * u(rng)), 0, 720 + 30 * u(rng), 0, f, 540 + 30 * u(rng), 0, 0, 1);
  r.D1 = (cv::Mat_<double>(1, 5) << -0.29 + 0.02 * u(rng), 0.13, 0.001, -0.001, 0);
  r.D2 = (cv::Mat_<double>(1, 5) << -0.28 + 0.02 * u(rng), 0.19, 0.0002, -0.001, 0);
  cv::Rodrigues(cv::Vec3d(0.01 * u(rng), 0.01 * u(rng), 0.005 * u(rng)), r.R);
  r.baseline = 0.06 + 0.01 * u(rng);
  // T maps left-camera coordinates into the right camera's: a camera at +B x sits at -B there.
  const cv::Vec3d t = -r.baseline * direction + cv::Vec3d(0.3 * u(rng), 0.3 * u(rng), 0.3 * u(rng)) * 1e-3;
  r.T = cv::Mat(t).clone();
  r.baseline = cv::norm(t);
  cv::stereoRectify(r.K1, r.D1, r.K2, r.D2, r.size, r.R, r.T, r.R1, r.R2, r.P1, r.P2, r.Q, cv::CALIB_ZERO_DISPARITY, 0);
  return r;
}

enum class Keys { kP, kQ, kPNoSize, kPWidthHeight };

// The file the stereo_calib sample's extrinsics.yml would be (R, T, R1, R2, P1, P2, Q) plus the
// intrinsics and a size, written by cv::FileStorage itself.
void WriteStorage(const std::string& path, const Rectified& r, Keys keys) {
  cv::FileStorage fs(path, cv::FileStorage::WRITE);
  if (keys == Keys::kPWidthHeight) fs << "image_width" << r.size.width << "image_height" << r.size.height;
  else if (keys != Keys::kPNoSize) fs << "imageSize" << r.size;
  fs << "M1" << r.K1 << "D1" << r.D1 << "M2" << r.K2 << "D2" << r.D2 << "R" << r.R << "T" << r.T << "R1" << r.R1
     << "R2" << r.R2;
  if (keys != Keys::kQ) fs << "P1" << r.P1 << "P2" << r.P2;
  if (keys != Keys::kP) fs << "Q" << r.Q;
}

TEST(CameraInfoForms, ReadsOpenCvStereoRectifyStorage) {
  const uint64_t seed = FreshSeed();
  const Rectified r = MakeRig(seed);
  const std::string dir = TempDir("cvfs");
  const double f = r.P1.at<double>(0, 0), cx = r.P1.at<double>(0, 2), cy = r.P1.at<double>(1, 2);
  for (const std::string ext : {".yml", ".xml"}) {
    for (auto [keys, tag] : {std::pair{Keys::kP, "p"}, std::pair{Keys::kQ, "q"}, std::pair{Keys::kPWidthHeight, "wh"}}) {
      const std::string path = dir + "/stereo_" + tag + ext;
      WriteStorage(path, r, keys);
      SCOPED_TRACE(path + " seed " + std::to_string(seed));
      const std::string head = Slurp(path).substr(0, 40);
      EXPECT_TRUE(head.rfind("%YAML:1.0", 0) == 0 || head.rfind("<?xml", 0) == 0) << head;
      auto c = CameraInfo::Load(path);
      ASSERT_TRUE(c.ok()) << c.error();
      EXPECT_EQ(c->width, 1440);
      EXPECT_EQ(c->height, 1080);
      // FileStorage writes doubles in full (%.16e): P1's numbers come back exactly; from Q they
      // pass through a sign change and 1/x, a few ulps.
      const double tol = keys == Keys::kQ ? 1e-12 : 0.0;
      EXPECT_NEAR(c->f(), f, tol * f);
      EXPECT_NEAR(c->cx(), cx, tol * cx);
      EXPECT_NEAR(c->cy(), cy, tol * cy);
      // The rectified baseline is the length of T: OpenCV's sign conventions (P2[0][3] = Tx f,
      // Q[3][2] = -1/Tx, Tx < 0 for a right camera at +x) read the right way round.
      EXPECT_NEAR(c->baseline(), r.baseline, 1e-12);
      EXPECT_EQ(c->R[0], r.R1.at<double>(0, 0));
      EXPECT_EQ(c->K[0], r.K1.at<double>(0, 0));
    }
  }
  // No size in the file: refused (the images are not the camera's word on the calibration's size).
  WriteStorage(dir + "/nosize.yml", r, Keys::kPNoSize);
  ExpectOneLineError(CameraInfo::Load(dir + "/nosize.yml"), "nosize.yml", "has no image size");
  fs::remove_all(dir);
}

TEST(CameraInfoForms, OpenCvStorageRejectsBadInput) {
  const uint64_t seed = FreshSeed();
  const std::string dir = TempDir("cvbad");
  auto expect = [&](const std::string& name, const std::string& want) {
    SCOPED_TRACE(name + " seed " + std::to_string(seed));
    ExpectOneLineError(CameraInfo::Load(dir + "/" + name), name, want);
  };
  // Rigs the reader cannot use: a vertical pair, the second camera at -x.
  WriteStorage(dir + "/vertical.yml", MakeRig(seed, {0, 1, 0}), Keys::kP);
  expect("vertical.yml", "vertical stereo pair");
  WriteStorage(dir + "/mirrored.yml", MakeRig(seed, {-1, 0, 0}), Keys::kP);
  expect("mirrored.yml", "P2[0][3] is positive");
  WriteStorage(dir + "/mirrored_q.yml", MakeRig(seed, {-1, 0, 0}), Keys::kQ);
  expect("mirrored_q.yml", "Q[3][2] is negative");
  Rectified r = MakeRig(seed);
  // Rectified without CALIB_ZERO_DISPARITY: the principal points differ.
  Rectified nz = MakeRig(seed);  // its own matrices: cv::Mat copies share their data
  cv::stereoRectify(nz.K1, nz.D1, nz.K2, nz.D2, nz.size, nz.R, nz.T, nz.R1, nz.R2, nz.P1, nz.P2, nz.Q, 0, 0);
  WriteStorage(dir + "/nonzero.yml", nz, Keys::kP);
  expect("nonzero.yml", "different cx");
  WriteStorage(dir + "/nonzero_q.yml", nz, Keys::kQ);
  expect("nonzero_q.yml", "different cx");
  // Bad numbers and shapes, written by FileStorage too.
  Rectified bad = r;
  bad.P2 = r.P2.clone();
  bad.P2.at<double>(1, 1) = std::nan("");
  WriteStorage(dir + "/nan.yml", bad, Keys::kP);
  expect("nan.yml", "P2 holds a NaN or infinite number");
  bad.P2 = r.P2(cv::Rect(0, 0, 3, 3)).clone();
  WriteStorage(dir + "/shape.xml", bad, Keys::kP);
  expect("shape.xml", "P2 is 3x3, expected 3x4");
  bad = r;
  bad.P1 = r.P1.clone();
  bad.P1.at<double>(0, 0) = -bad.P1.at<double>(0, 0);
  bad.P1.at<double>(1, 1) = -bad.P1.at<double>(1, 1);
  WriteStorage(dir + "/negf.yml", bad, Keys::kP);
  expect("negf.yml", "non-positive focal length");
  bad = r;
  bad.size = cv::Size(100000, 1080);
  WriteStorage(dir + "/huge.yml", bad, Keys::kP);
  expect("huge.yml", "imageSize width 100000 is outside 1..65536");
  {
    cv::FileStorage fs(dir + "/onlyP1.yml", cv::FileStorage::WRITE);
    fs << "imageSize" << r.size << "P1" << r.P1;
  }
  expect("onlyP1.yml", "has P1 but no P2");
  {
    cv::FileStorage fs(dir + "/none.xml", cv::FileStorage::WRITE);
    fs << "imageSize" << r.size << "M1" << r.K1;
  }
  expect("none.xml", "has neither P1 and P2 nor Q");
  // Hand-edited files: rows x cols against data, wrong types, a header forging a huge matrix,
  // a truncated file, garbage after the directive.
  WriteStorage(dir + "/good.yml", r, Keys::kP);
  WriteStorage(dir + "/good.xml", r, Keys::kP);
  const std::string yml = Slurp(dir + "/good.yml"), xml = Slurp(dir + "/good.xml");
  auto edit = [&](const std::string& name, std::string text, const std::string& a, const std::string& b) {
    const size_t at = text.find(a);
    ASSERT_NE(at, std::string::npos) << a;
    WriteText(dir + "/" + name, text.replace(at, a.size(), b));
  };
  edit("rows.yml", yml, "P2: !!opencv-matrix\n   rows: 3", "P2: !!opencv-matrix\n   rows: 2");
  expect("rows.yml", "P2 is 2x4 but its data holds 12 numbers");
  edit("forged.yml", yml, "P2: !!opencv-matrix\n   rows: 3\n   cols: 4", "P2: !!opencv-matrix\n   rows: 60000\n   cols: 60000");
  expect("forged.yml", "P2 is 60000x60000 but its data holds 12 numbers");
  edit("dt.yml", yml, "P2: !!opencv-matrix\n   rows: 3\n   cols: 4\n   dt: d", "P2: !!opencv-matrix\n   rows: 3\n   cols: 4\n   dt: u");
  expect("dt.yml", "P2 has element type 'u'");
  edit("words.yml", yml, "imageSize: [ 1440, 1080 ]", "imageSize: [ wide, 1080 ]");
  expect("words.yml", "imageSize width is not an integer");
  edit("scalar.yml", yml, "P2: !!opencv-matrix", "P2: 3\nP2x: !!opencv-matrix");
  expect("scalar.yml", "P2 is not a matrix");
  edit("cols.xml", xml, "<P2 type_id=\"opencv-matrix\">\n  <rows>3</rows>\n  <cols>4</cols>",
       "<P2 type_id=\"opencv-matrix\">\n  <rows>3</rows>\n  <cols>5</cols>");
  expect("cols.xml", "P2 is 3x5 but its data holds 12 numbers");
  WriteText(dir + "/truncated.yml", yml.substr(0, yml.find("P2:") + 30));
  expect("truncated.yml", "P2 ");
  WriteText(dir + "/truncated.xml", xml.substr(0, xml.find("<P2") + 30));
  expect("truncated.xml", "is not a readable OpenCV FileStorage file (line ");
  WriteText(dir + "/junk.yml", "%YAML:1.0\n---\n{{{ ]]] :::\n");
  expect("junk.yml", "is not a readable OpenCV FileStorage file (line 3: ");
  fs::remove_all(dir);
}

// A capture names its camera_info file; anything that leaves the folder is refused, naming
// capture.json.
TEST(CameraInfoForms, CaptureFollowsOnlyAFileInsideItsFolder) {
  const std::string dir = TempDir("escape");
  Capture c;
  c.cluster_id = "c0001";
  c.date = "2022-05-24";
  c.camera = CameraInfo::FromIntrinsics(16, 12, 20.0, 7.5, 5.5, 0.06);
  c.left = cv::Mat3b(12, 16, cv::Vec3b(1, 2, 3));
  c.right = c.left.clone();
  ASSERT_TRUE(c.Save(dir + "/cap").ok());
  ASSERT_TRUE(Capture::Load(dir + "/cap").ok());
  fs::copy(dir + "/cap/camera_info.yml", dir + "/outside.yml");
  const std::string json = Slurp(dir + "/cap/capture.json");
  for (const std::string& bad : std::vector<std::string>{"../outside.yml", dir + "/outside.yml", "sub/../../outside.yml", ".."}) {
    SCOPED_TRACE(bad);
    std::string j = json;
    const std::string key = "\"camera_info\": \"camera_info.yml\"";
    const size_t at = j.find(key);
    ASSERT_NE(at, std::string::npos) << j;
    WriteText(dir + "/cap/capture.json", j.replace(at, key.size(), "\"camera_info\": \"" + bad + "\""));
    auto r = Capture::Load(dir + "/cap");
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().find("capture.json: camera_info '" + bad + "' is not a file name inside the capture folder"),
              std::string::npos)
        << r.error();
    EXPECT_EQ(r.error().find('\n'), std::string::npos) << r.error();
    // Nor does Save write there.
    c.camera_info_file = bad;
    EXPECT_FALSE(c.Save(dir + "/cap2").ok());
  }
  EXPECT_FALSE(fs::exists(dir + "/cap2"));
  // labels.json's gt_disparity names a file of the capture too.
  c.camera_info_file = "camera_info.yml";
  c.labels = Labels{};
  c.labels->gt_disparity = "gt_disparity.pfm";
  c.gt_disparity = cv::Mat1f(12, 16, 2.5f);
  ASSERT_TRUE(c.Save(dir + "/cap").ok());
  ASSERT_TRUE(Capture::Load(dir + "/cap").ok());
  std::string labels = Slurp(dir + "/cap/labels.json");
  ASSERT_NE(labels.find("\"gt_disparity.pfm\""), std::string::npos) << labels;
  WriteText(dir + "/cap/labels.json", labels.replace(labels.find("\"gt_disparity.pfm\""), 18, "\"../gt.pfm\""));
  auto r = Capture::Load(dir + "/cap");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("labels.json: gt_disparity '../gt.pfm' is not a file name inside the capture folder"),
            std::string::npos)
      << r.error();
  fs::remove_all(dir);
}

// `pomona extract` on a synthetic capture whose camera_info.yml is replaced by the same camera
// as a camera_calibration file (numbers in full, so that the clouds can be compared bit for bit),
// and by a cv::FileStorage XML file that capture.json names instead: the same clouds.
TEST(ExtractCameraForms, EveryFormGivesTheSameClouds) {
  const std::string dir = TempDir("extract");
  const uint64_t seed = FreshSeed() % 100000;
  ASSERT_EQ(Sh(std::string(POMONA_CLI) + " synth --out " + dir + "/ds --clusters 1 --seed " + std::to_string(seed) +
               " > /dev/null"), 0);
  std::string cap;
  for (const auto& e : fs::directory_iterator(dir + "/ds"))
    if (fs::exists(e.path() / "capture.json") && (cap.empty() || e.path().string() < cap)) cap = e.path().string();
  ASSERT_FALSE(cap.empty());
  auto cam = CameraInfo::Load(cap + "/camera_info.yml");
  ASSERT_TRUE(cam.ok()) << cam.error();
  auto extract = [&](const std::string& capture, const std::string& out) {
    return Sh(std::string(POMONA_CLI) + " extract " + capture + " --out " + out + " > /dev/null");
  };
  ASSERT_EQ(extract(cap, dir + "/original.ply"), 0);
  const std::string original = Slurp(dir + "/original.ply");
  ASSERT_NE(original.find("element vertex"), std::string::npos);

  auto list = [](const double* v, size_t n) {
    std::string s = "[";
    char buf[40];
    for (size_t i = 0; i < n; ++i) {
      std::snprintf(buf, sizeof buf, "%.17g", v[i]);
      s += (i ? ", " : "") + std::string(buf);
    }
    return s + "]\n";
  };
  fs::copy(cap, dir + "/ost", fs::copy_options::recursive);
  std::ostringstream o;
  o << "image_width: " << cam->width << "\nimage_height: " << cam->height << "\ncamera_name: narrow_stereo/right\n"
    << "camera_matrix:\n  rows: 3\n  cols: 3\n  data: " << list(cam->K.data(), 9) << "distortion_model: "
    << cam->distortion_model << "\ndistortion_coefficients:\n  rows: 1\n  cols: " << cam->D.size()
    << "\n  data: " << list(cam->D.data(), cam->D.size()) << "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: "
    << list(cam->R.data(), 9) << "projection_matrix:\n  rows: 3\n  cols: 4\n  data: " << list(cam->P.data(), 12) << "\n";
  WriteText(dir + "/ost/camera_info.yml", o.str());
  ASSERT_EQ(extract(dir + "/ost", dir + "/ost.ply"), 0);
  EXPECT_TRUE(Slurp(dir + "/ost.ply") == original) << "camera_calibration form gave other clouds";

  fs::copy(cap, dir + "/cvfs", fs::copy_options::recursive);
  fs::remove(dir + "/cvfs/camera_info.yml");
  {
    cv::Mat P2(3, 4, CV_64F, cam->P.data()), P1 = P2.clone();
    P1.at<double>(0, 3) = 0;
    cv::FileStorage fs(dir + "/cvfs/stereo.xml", cv::FileStorage::WRITE);
    fs << "imageSize" << cv::Size(cam->width, cam->height) << "P1" << P1 << "P2" << P2;
  }
  std::string json = Slurp(cap + "/capture.json");
  const std::string key = "\"camera_info\": \"camera_info.yml\"";
  ASSERT_NE(json.find(key), std::string::npos) << json;
  WriteText(dir + "/cvfs/capture.json", json.replace(json.find(key), key.size(), "\"camera_info\": \"stereo.xml\""));
  ASSERT_EQ(extract(dir + "/cvfs", dir + "/cvfs.ply"), 0);
  EXPECT_TRUE(Slurp(dir + "/cvfs.ply") == original) << "FileStorage form gave other clouds";
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pomona::test
