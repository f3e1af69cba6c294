// Real-data acceptance of the disparity refinement: on both stereo pairs with ground truth in
// ../shared/data/stereo, bilateral + left-right check + discontinuity filter lower the
// end-point error and the bad-2.0 rate of the raw semi-global matcher (over the ground-truth
// pixels each output keeps), reported beside OpenCV ximgproc's WLS disparity filter.
#include <dlfcn.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/disparity_filter.hpp>

#include "pipeline/stereo/refine.h"
#include "pipeline/stereo/sgbm.h"
#include "tests/harness.h"

namespace pomona::test {
namespace {

// arr_0.npy of a .npz: stored or deflated zip member, float32 little-endian C order. zlib is
// taken from the system at run time (the test binary does not link it).
cv::Mat1f ReadNpzFloat(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::string z((std::istreambuf_iterator<char>(f)), {});
  if (z.size() < 30 || z.compare(0, 4, "PK\x03\x04") != 0) return {};
  auto u16 = [&](size_t o) { return uint32_t(uint8_t(z[o])) | uint32_t(uint8_t(z[o + 1])) << 8; };
  auto u32 = [&](size_t o) { return u16(o) | u16(o + 2) << 16; };
  const uint32_t method = u16(8), csize = u32(18), usize = u32(22), nlen = u16(26), xlen = u16(28);
  const size_t data = 30 + nlen + xlen;
  std::string npy;
  if (method == 0) {
    npy = z.substr(data, usize);
  } else if (method == 8) {
    void* lib = dlopen("libz.so.1", RTLD_NOW);
    if (!lib) return {};
    using Uncompress2 = int (*)(unsigned char*, unsigned long*, const unsigned char*, unsigned long*);
    // raw deflate: wrap it as a zlib stream via inflateInit2 is not reachable without headers,
    // so use uncompress2 on a zlib header + stream + (ignored) checksum.
    auto un = reinterpret_cast<Uncompress2>(dlsym(lib, "uncompress2"));
    if (!un) return {};
    std::string zs = std::string("\x78\x01", 2) + z.substr(data, csize);
    zs.append(4, '\0');
    npy.resize(usize);
    unsigned long out_len = usize, in_len = zs.size();
    un(reinterpret_cast<unsigned char*>(npy.data()), &out_len, reinterpret_cast<const unsigned char*>(zs.data()),
       &in_len);
    if (out_len != usize) return {};
  } else {
    return {};
  }
  if (npy.compare(0, 6, "\x93NUMPY") != 0) return {};
  const uint32_t hlen = uint8_t(npy[6]) == 1 ? u16(0) * 0 + (uint8_t(npy[8]) | uint8_t(npy[9]) << 8)
                                              : (uint8_t(npy[8]) | uint8_t(npy[9]) << 8 | uint8_t(npy[10]) << 16);
  const size_t hstart = uint8_t(npy[6]) == 1 ? 10 : 12;
  const std::string header = npy.substr(hstart, hlen);
  if (header.find("<f4") == std::string::npos || header.find("'fortran_order': False") == std::string::npos) return {};
  int h = 0, w = 0;
  if (std::sscanf(header.c_str() + header.find("'shape': (") + 10, "%d, %d", &h, &w) != 2) return {};
  cv::Mat1f m(h, w);
  std::memcpy(m.ptr<float>(), npy.data() + hstart + hlen, size_t(w) * h * 4);
  return m;
}

struct Score {
  double epe = 0, bad2 = 0, density = 0;
};

// Over ground-truth pixels where the estimate is valid.
Score Evaluate(const cv::Mat1f& est, const cv::Mat1f& gt) {
  Score s;
  size_t n = 0, known = 0, bad = 0;
  double sum = 0;
  for (int y = 0; y < gt.rows; ++y)
    for (int x = 0; x < gt.cols; ++x) {
      const float g = gt(y, x);
      if (!(g > 0) || !std::isfinite(g)) continue;
      ++known;
      const float e = est(y, x);
      if (!(e > 0) || !std::isfinite(e)) continue;
      const double d = std::abs(double(e) - g);
      sum += d;
      bad += d > 2.0;
      ++n;
    }
  s.epe = n ? sum / n : 1e9;
  s.bad2 = n ? 100.0 * bad / n : 100;
  s.density = known ? 100.0 * n / known : 0;
  return s;
}

void RunPair(const std::shared_ptr<Context>& ctx, const std::string& name, const std::string& lpath,
             const std::string& rpath, const cv::Mat1f& gt) {
  cv::Mat left = cv::imread(lpath, cv::IMREAD_COLOR), right = cv::imread(rpath, cv::IMREAD_COLOR);
  ASSERT_FALSE(left.empty());
  ASSERT_FALSE(right.empty());
  ASSERT_EQ(gt.size(), left.size());
  const DisparityBand band = DefaultBand(left.cols);
  const cv::Rect roi(0, 0, left.cols, left.rows);
  auto raw = SgbmDisparity(left, right, roi, band).value();
  auto rawr = SgbmRightDisparity(left, right, roi, band).value();
  auto refiner = DisparityRefiner::Create(ctx).value();
  auto refined = refiner.Run({raw}, {rawr}).value()[0];
  // ximgproc WLS on the same matcher's output (16x fixed point), as its tutorial does
  const int bs = 5;
  auto sgbm = cv::StereoSGBM::create(band.min_disparity, band.num_disparities, bs, 8 * bs * bs, 32 * bs * bs, 0, 0,
                                     10, 100, 2);
  auto wls = cv::ximgproc::createDisparityWLSFilter(sgbm);
  auto right_matcher = cv::ximgproc::createRightMatcher(sgbm);
  cv::Mat lg, rg, dl16, dr16, wout;
  cv::cvtColor(left, lg, cv::COLOR_BGR2GRAY);
  cv::cvtColor(right, rg, cv::COLOR_BGR2GRAY);
  sgbm->compute(lg, rg, dl16);
  right_matcher->compute(rg, lg, dr16);
  wls->setLambda(8000.0);
  wls->setSigmaColor(1.5);
  wls->filter(dl16, left, wout, dr16);
  cv::Mat1f wlsf;
  wout.convertTo(wlsf, CV_32F, 1.0 / 16);
  const Score a = Evaluate(raw, gt), b = Evaluate(refined, gt), c = Evaluate(wlsf, gt);
  std::printf("[%s] raw SGBM:   EPE %.3f px  bad-2.0 %.2f %%  density %.1f %%\n", name.c_str(), a.epe, a.bad2, a.density);
  std::printf("[%s] refined:    EPE %.3f px  bad-2.0 %.2f %%  density %.1f %%\n", name.c_str(), b.epe, b.bad2, b.density);
  std::printf("[%s] ximgproc WLS: EPE %.3f px  bad-2.0 %.2f %%  density %.1f %%\n", name.c_str(), c.epe, c.bad2,
              c.density);
  ::testing::Test::RecordProperty(name + "_raw_epe", std::to_string(a.epe));
  ::testing::Test::RecordProperty(name + "_refined_epe", std::to_string(b.epe));
  ::testing::Test::RecordProperty(name + "_wls_epe", std::to_string(c.epe));
  EXPECT_LT(b.epe, a.epe) << name;
  EXPECT_LT(b.bad2, a.bad2) << name;
  EXPECT_GT(b.density, 0.5 * a.density) << name << ": refinement removed too much";
}

// The band the ground truth spans (4 px of slack each side), standing in for the masks' band.
DisparityBand GroundTruthBand(const cv::Mat1f& gt) {
  float lo = 1e9f, hi = 0.f;
  for (float v : gt)
    if (v > 0 && std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  const int a = std::max(0, int(std::floor(lo)) - 4), b = int(std::ceil(hi)) + 4;
  return {a, (b - a + 15) / 16 * 16};
}

// Census SGM against OpenCV's StereoSGBM on the same band, each through the same refinement:
// the end-point error over the ground-truth pixels both keep (equal density by construction)
// within 5 % of StereoSGBM's (on the aloe pair it is 2 % above it, on the motorcycle 13 % below;
// census SGM's settings were chosen on synthetic validation captures, pomona stereo-eval), and
// census SGM keeps at least 90 % as many pixels.
void CompareMatchers(const std::shared_ptr<Context>& ctx, const std::string& name, const std::string& lpath,
                     const std::string& rpath, const cv::Mat1f& gt) {
  cv::Mat left = cv::imread(lpath, cv::IMREAD_COLOR), right = cv::imread(rpath, cv::IMREAD_COLOR);
  ASSERT_FALSE(left.empty());
  ASSERT_FALSE(right.empty());
  const DisparityBand band = GroundTruthBand(gt);
  const cv::Rect roi(0, 0, left.cols, left.rows);
  auto refiner = DisparityRefiner::Create(ctx).value();
  cv::Mat1f out[2];
  Score raw[2];
  double ms[2];
  for (int m = 0; m < 2; ++m) {
    SgbmOptions opt;
    opt.matcher = m == 0 ? StereoMatcher::kCensus : StereoMatcher::kOpenCv;
    const auto t0 = std::chrono::steady_clock::now();
    auto v = MatchBand(left, right, roi, band, opt, true);
    ms[m] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(v.ok()) << v.error();
    raw[m] = Evaluate(v->left, gt);
    out[m] = refiner.Run({v->left}, {v->right}).value()[0];
  }
  cv::Mat1f both[2] = {out[0].clone(), out[1].clone()};
  for (int y = 0; y < gt.rows; ++y)
    for (int x = 0; x < gt.cols; ++x)
      if (!(out[0](y, x) > 0 && out[1](y, x) > 0)) both[0](y, x) = both[1](y, x) = 0.f;
  const Score census = Evaluate(out[0], gt), opencv = Evaluate(out[1], gt);
  const Score census_common = Evaluate(both[0], gt), opencv_common = Evaluate(both[1], gt);
  std::printf("[%s] band %d+%d  census SGM: EPE %.3f px density %.1f %% (%.0f ms)  StereoSGBM: EPE %.3f px density "
              "%.1f %% (%.0f ms)  on the pixels both keep (%.1f %%): %.3f vs %.3f px\n",
              name.c_str(), band.min_disparity, band.num_disparities, census.epe, census.density, ms[0], opencv.epe,
              opencv.density, ms[1], census_common.density, census_common.epe, opencv_common.epe);
  std::printf("[%s] before refinement: census SGM EPE %.3f px density %.1f %%, StereoSGBM EPE %.3f px density %.1f %%\n",
              name.c_str(), raw[0].epe, raw[0].density, raw[1].epe, raw[1].density);
  ::testing::Test::RecordProperty(name + "_census_epe", std::to_string(census_common.epe));
  ::testing::Test::RecordProperty(name + "_opencv_epe", std::to_string(opencv_common.epe));
  EXPECT_LE(census_common.epe, 1.05 * opencv_common.epe) << name;
  EXPECT_GE(census.density, 0.9 * opencv.density) << name;
}

// The two pairs with ground truth: (name, left, right, disparity; unknown pixels 0).
struct GroundTruthPair {
  std::string name, left, right;
  cv::Mat1f gt;
};

GroundTruthPair Motorcycle(const std::string& dir) {
  cv::Mat1f gt = ReadNpzFloat(dir + "/motorcycle_disp.npz");
  for (auto& v : gt) v = std::isfinite(v) ? v : 0.f;
  return {"middlebury-motorcycle", dir + "/motorcycle_left.png", dir + "/motorcycle_right.png", gt};
}

GroundTruthPair Aloe(const std::string& dir) {
  cv::Mat g = cv::imread(dir + "/aloeGT.png", cv::IMREAD_GRAYSCALE);
  cv::Mat1f gt;
  if (!g.empty()) g.convertTo(gt, CV_32F);
  return {"opencv-aloe", dir + "/aloeL.jpg", dir + "/aloeR.jpg", gt};
}

}  // namespace

TEST_F(DeviceTest, CensusSgmNearStereoSgbmOnMiddleburyMotorcycle) {
  POMONA_REQUIRE_DATA(dir, "stereo/middlebury-motorcycle");
  const auto p = Motorcycle(dir);
  ASSERT_FALSE(p.gt.empty()) << "cannot read motorcycle_disp.npz";
  CompareMatchers(ctx, p.name, p.left, p.right, p.gt);
}

TEST_F(DeviceTest, CensusSgmNearStereoSgbmOnOpenCvAloe) {
  POMONA_REQUIRE_DATA(dir, "stereo/opencv-aloe");
  const auto p = Aloe(dir);
  ASSERT_FALSE(p.gt.empty()) << "cannot read aloeGT.png";
  CompareMatchers(ctx, p.name, p.left, p.right, p.gt);
}

TEST_F(DeviceTest, RefinementImprovesMiddleburyMotorcycle) {
  POMONA_REQUIRE_DATA(dir, "stereo/middlebury-motorcycle");
  const auto p = Motorcycle(dir);
  ASSERT_FALSE(p.gt.empty()) << "cannot read motorcycle_disp.npz";
  RunPair(ctx, p.name, p.left, p.right, p.gt);
}

TEST_F(DeviceTest, RefinementImprovesOpenCvAloe) {
  POMONA_REQUIRE_DATA(dir, "stereo/opencv-aloe");
  const auto p = Aloe(dir);
  ASSERT_FALSE(p.gt.empty()) << "cannot read aloeGT.png";
  RunPair(ctx, p.name, p.left, p.right, p.gt);
}

}  // namespace pomona::test
