// Whole-capture extraction on a synthetic capture, per stage, on both backends, beside the stack
// a user would run instead: OpenCV's semi-global matcher on the full frame with ximgproc's WLS
// filter (the refinement's peer). Set POMONA_BENCH_CAPTURE to a capture folder (e.g. one written
// by `pomona synth`); skipped without it. The cloud filters' peers (PCL) are in
// cloud_filters_pcl_bench.cpp, the matcher's (PyTorch) in matcher_bench.cpp.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/disparity_filter.hpp>

#include "bench/bench_util.h"
#include "pipeline/capture/png_rows.h"
#include "pipeline/clouds/capture_clouds.h"
#include "pipeline/capture/file_util.h"

namespace pomona::bench {

static Capture* BenchCapture() {
  static std::unique_ptr<Capture> c = []() -> std::unique_ptr<Capture> {
    const char* dir = std::getenv("POMONA_BENCH_CAPTURE");
    if (!dir) return nullptr;
    auto r = Capture::Load(dir);
    if (!r.ok()) return nullptr;
    return std::make_unique<Capture>(std::move(r).value());
  }();
  return c.get();
}

// Per-stage wall times of the last iteration as counters (ms per capture).
static void StageCounters(benchmark::State& state, const ExtractTimes& t) {
  state.counters["stereo_ms"] = t.stereo_ms;
  state.counters["refine_ms"] = t.refine_ms;
  state.counters["tag_ms"] = t.tag_ms;
  state.counters["clouds_ms"] = t.clouds_ms;
}

// Stereo pair to fruitlet clouds: semi-global matching on the masks' region, refinement, clouds, tag.
static void BM_extract_capture_sgbm(benchmark::State& state, ContextFn make_ctx) {
  Capture* c = BenchCapture();
  if (!c) return state.SkipWithError("set POMONA_BENCH_CAPTURE to a capture folder");
  Capture cap = *c;
  cap.disparity = cv::Mat1f();
  auto ctx = make_ctx();
  auto x = CaptureExtractor::Create(ctx).value();  // made once, as a robot or a batch run does
  ExtractTimes t;
  for (auto _ : state) t = x.Run({&cap}).value()[0].times;
  StageCounters(state, t);
  LabelBackend(state, *ctx);
}
BENCHMARK_CAPTURE(BM_extract_capture_sgbm, vulkan, &BenchContext)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK_CAPTURE(BM_extract_capture_sgbm, native, &NativeBenchContext)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);

static void BM_extract_capture_given_disparity(benchmark::State& state, ContextFn make_ctx) {
  Capture* c = BenchCapture();
  if (!c) return state.SkipWithError("set POMONA_BENCH_CAPTURE to a capture folder");
  if (c->disparity.empty()) return state.SkipWithError("the capture has no disparity.pfm");
  auto ctx = make_ctx();
  CaptureCloudOptions opt;
  opt.detect_tag = false;
  auto x = CaptureExtractor::Create(ctx, opt).value();
  ExtractTimes t;
  for (auto _ : state) t = x.Run({c}).value()[0].times;
  StageCounters(state, t);
  LabelBackend(state, *ctx);
}
BENCHMARK_CAPTURE(BM_extract_capture_given_disparity, vulkan, &BenchContext)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_extract_capture_given_disparity, native, &NativeBenchContext)->Unit(benchmark::kMillisecond)->UseRealTime();

// The peer: cv::StereoSGBM on the full frame over the rig's band, its right matcher, and
// ximgproc's WLS filter, as OpenCV's disparity-filtering tutorial runs them.
static void BM_extract_stereo_opencv_sgbm_wls(benchmark::State& state) {
  Capture* c = BenchCapture();
  if (!c) return state.SkipWithError("set POMONA_BENCH_CAPTURE to a capture folder");
  if (c->left.empty() || !c->camera) return state.SkipWithError("the capture has no stereo pair");
  cv::setNumThreads(NativeBenchThreads());
  const CaptureCloudOptions opt;
  const DisparityBand band = BandFromRig(c->camera->f(), c->camera->baseline(), opt.z_near, opt.z_far);
  const int bs = opt.sgbm.block_size;
  auto sgbm = cv::StereoSGBM::create(band.min_disparity, band.num_disparities, bs, 8 * bs * bs, 32 * bs * bs, 0, 0,
                                     opt.sgbm.uniqueness, opt.sgbm.speckle_window, opt.sgbm.speckle_range);
  auto wls = cv::ximgproc::createDisparityWLSFilter(sgbm);
  auto right_matcher = cv::ximgproc::createRightMatcher(sgbm);
  wls->setLambda(8000.0);
  wls->setSigmaColor(1.5);
  cv::Mat lg, rg, dl16, dr16, out;
  cv::cvtColor(c->left, lg, cv::COLOR_BGR2GRAY);
  cv::cvtColor(c->right, rg, cv::COLOR_BGR2GRAY);
  double sgbm_ms = 0, wls_ms = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    sgbm->compute(lg, rg, dl16);
    right_matcher->compute(rg, lg, dr16);
    const auto t1 = std::chrono::steady_clock::now();
    wls->filter(dl16, c->left, out, dr16);
    const auto t2 = std::chrono::steady_clock::now();
    sgbm_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    wls_ms = std::chrono::duration<double, std::milli>(t2 - t1).count();
    benchmark::DoNotOptimize(out.data);
  }
  state.counters["stereo_ms"] = sgbm_ms;
  state.counters["refine_ms"] = wls_ms;
  state.counters["threads"] = NativeBenchThreads();
}
BENCHMARK(BM_extract_stereo_opencv_sgbm_wls)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

// The semi-global matcher alone on the product's problem: the masks' region (roi_margin around
// their boxes) and the band NarrowBand gives it, both views (the left-right check's input), one
// thread. census: census SGM on the host's fastest CPU path; opencv: cv::StereoSGBM on the same
// crop and band, its right view from the mirrored pair (what the front end ran before census SGM).
struct BandProblem {
  cv::Rect roi;
  DisparityBand band;
};
static const BandProblem* BenchBand() {
  static std::unique_ptr<BandProblem> b = []() -> std::unique_ptr<BandProblem> {
    Capture* c = BenchCapture();
    if (!c || c->left.empty() || !c->camera) return nullptr;
    const CaptureCloudOptions opt;
    std::vector<cv::Rect> boxes;
    std::vector<cv::Point> px;
    for (const auto& m : c->masks) {
      boxes.push_back(m.bbox);
      const auto p = m.Pixels();
      for (size_t k = 0; k < p.size(); k += 4) px.push_back(p[k]);
    }
    auto out = std::make_unique<BandProblem>();
    out->roi = MaskRegion(boxes, opt.roi_margin, c->left.size());
    out->band = NarrowBand(c->left, c->right, out->roi,
                           BandFromRig(c->camera->f(), c->camera->baseline(), opt.z_near, opt.z_far), px, opt.sgbm);
    return out;
  }();
  return b.get();
}

static void BM_stereo_band(benchmark::State& state, StereoMatcher matcher) {
  Capture* c = BenchCapture();
  const BandProblem* b = BenchBand();
  if (!c || !b) return state.SkipWithError("set POMONA_BENCH_CAPTURE to a capture folder with a stereo pair");
  cv::setNumThreads(1);
  SgbmOptions opt;
  opt.matcher = matcher;
  for (auto _ : state) {
    auto v = MatchBand(c->left, c->right, b->roi, b->band, opt, true);
    if (!v.ok()) return state.SkipWithError(v.error().c_str());
    benchmark::DoNotOptimize(v->left.data);
  }
  state.counters["roi_px"] = double(b->roi.area());
  state.counters["disparities"] = b->band.num_disparities;
  cv::setNumThreads(NativeBenchThreads());
}
BENCHMARK_CAPTURE(BM_stereo_band, census, StereoMatcher::kCensus)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_stereo_band, opencv, StereoMatcher::kOpenCv)->Unit(benchmark::kMillisecond)->UseRealTime();

// cv::StereoSGBM::compute alone on the same crops (prepared outside the timing: the grey
// crop, the right crop shifted by the band's minimum, and their mirrors for the right view),
// the matcher's own time without the wrapper's copies.
static void BM_stereo_band_sgbm_compute(benchmark::State& state) {
  Capture* c = BenchCapture();
  const BandProblem* b = BenchBand();
  if (!c || !b) return state.SkipWithError("set POMONA_BENCH_CAPTURE to a capture folder with a stereo pair");
  cv::setNumThreads(1);
  const SgbmOptions o;
  const int num = b->band.num_disparities, bs = o.block_size;
  cv::Mat lg, rg;
  cv::cvtColor(c->left, lg, cv::COLOR_BGR2GRAY);
  cv::cvtColor(c->right, rg, cv::COLOR_BGR2GRAY);
  const cv::Range rows(b->roi.y, b->roi.y + b->roi.height);
  const int xa = b->roi.x - num, width = b->roi.width + num;
  const cv::Mat lc = CropPadded(lg, xa, width, rows), rc = CropPadded(rg, xa - b->band.min_disparity, width, rows);
  cv::Mat lf, rf;
  cv::flip(rc, lf, 1);
  cv::flip(lc, rf, 1);
  auto sgbm = cv::StereoSGBM::create(0, num, bs, 8 * bs * bs, 32 * bs * bs, 0, 0, o.uniqueness, o.speckle_window,
                                     o.speckle_range, o.mode);
  cv::Mat dl, dr;
  for (auto _ : state) {
    sgbm->compute(lc, rc, dl);
    sgbm->compute(lf, rf, dr);
    benchmark::DoNotOptimize(dr.data);
  }
  state.counters["disparities"] = num;
  cv::setNumThreads(NativeBenchThreads());
}
BENCHMARK(BM_stereo_band_sgbm_compute)->Unit(benchmark::kMillisecond)->UseRealTime();

// census_sgm's CPU paths on the band's crop (the kernel without the crops and the speckle filter).
static void BM_census_sgm(benchmark::State& state, SgmIsa isa) {
  Capture* c = BenchCapture();
  const BandProblem* b = BenchBand();
  if (!c || !b) return state.SkipWithError("set POMONA_BENCH_CAPTURE to a capture folder with a stereo pair");
  if (!SgmIsaAvailable(isa)) return state.SkipWithError((std::string("this CPU has no ") + ToString(isa)).c_str());
  const int num = b->band.num_disparities;
  cv::Mat lg, rg;
  cv::cvtColor(c->left, lg, cv::COLOR_BGR2GRAY);
  cv::cvtColor(c->right, rg, cv::COLOR_BGR2GRAY);
  // The front end's crops (CensusDisparity): num - 1 columns left of the roi, the right one shifted.
  const cv::Range rows(b->roi.y, b->roi.y + b->roi.height);
  const int xa = b->roi.x - (num - 1), width = b->roi.width + num - 1;
  const cv::Mat l = CropPadded(lg, xa, width, rows), r = CropPadded(rg, xa - b->band.min_disparity, width, rows);
  const SgmProblem pr{uint32_t(l.cols), uint32_t(l.rows), uint32_t(num), float(b->band.min_disparity)};
  std::vector<float> ol(l.total()), orr(l.total());
  for (auto _ : state) {
    auto st = CensusSgm::Compute(l.ptr<uint8_t>(), r.ptr<uint8_t>(), ol.data(), orr.data(), pr, SgmParams{}, isa);
    if (!st.ok()) return state.SkipWithError(st.error().c_str());
    benchmark::DoNotOptimize(ol.data());
  }
  state.counters["Mcells/s"] = benchmark::Counter(double(l.total()) * num * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK_CAPTURE(BM_census_sgm, baseline, SgmIsa::kBaseline)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_census_sgm, avx512bw, SgmIsa::kAvx512)->Unit(benchmark::kMillisecond)->UseRealTime();

// Reading a capture as extract-dataset does (CaptureFiles::ForExtraction: both PNGs decoded at
// once, the right one down to the masks' band, masks, camera), and decoding its left image alone:
// OpenCV's cv::imdecode beside the project's libpng reader (DecodePngRows, every row).
static void BM_capture_read(benchmark::State& state) {
  const char* dir = std::getenv("POMONA_BENCH_CAPTURE");
  if (!dir) return state.SkipWithError("set POMONA_BENCH_CAPTURE to a capture folder");
  for (auto _ : state) {
    auto c = Capture::Load(dir, CaptureFiles::ForExtraction());
    if (!c.ok()) return state.SkipWithError(c.error().c_str());
    benchmark::DoNotOptimize(c->left.data);
  }
}
BENCHMARK(BM_capture_read)->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_png_decode(benchmark::State& state, bool opencv) {
  const char* dir = std::getenv("POMONA_BENCH_CAPTURE");
  if (!dir) return state.SkipWithError("set POMONA_BENCH_CAPTURE to a capture folder");
  const std::string path = std::string(dir) + "/left.png";
  auto bytes = ReadTextFile(path);
  if (!bytes.ok()) return state.SkipWithError(bytes.error().c_str());
  for (auto _ : state) {
    if (opencv) {
      cv::Mat img = cv::imdecode(cv::Mat(1, int(bytes->size()), CV_8U, bytes->data()), cv::IMREAD_COLOR);
      benchmark::DoNotOptimize(img.data);
    } else {
      auto img = DecodePngRows(*bytes, INT32_MAX, path);
      if (!img.ok()) return state.SkipWithError(img.error().c_str());
      benchmark::DoNotOptimize(img->data);
    }
  }
}
BENCHMARK_CAPTURE(BM_png_decode, opencv, true)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_png_decode, libpng_rows, false)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace pomona::bench
