#include "kernels/stereo/census_sgm.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "tests/harness.h"

namespace pomona::test {
namespace {

// A rectified pair of textured planes: a background at disparity index bg and a disc nearer
// (fg), the right image the left one seen from x - k, with sensor noise. truth: per left pixel.
struct Pair {
  std::vector<uint8_t> left, right;
  std::vector<float> truth;
};

Pair MakePair(int w, int h, int bg, int fg, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> tex(0, 255), noise(-2, 2);
  // Texture a little smoother than white noise, as a camera's is.
  std::vector<int> t(size_t(w + 64) * h);
  for (auto& v : t) v = tex(rng);
  std::vector<int> s(t.size());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w + 64; ++x) {
      const int xl = std::max(x - 1, 0), xr = std::min(x + 1, w + 63);
      s[size_t(y) * (w + 64) + x] = (t[size_t(y) * (w + 64) + xl] + 2 * t[size_t(y) * (w + 64) + x] +
                                     t[size_t(y) * (w + 64) + xr]) / 4;
    }
  auto disc = [&](int x, int y) { return (x - w * 0.6) * (x - w * 0.6) + (y - h * 0.5) * (y - h * 0.5) < h * h * 0.09; };
  Pair p;
  p.left.resize(size_t(w) * h), p.right.resize(size_t(w) * h), p.truth.resize(size_t(w) * h);
  // The scene's texture lives in left-image coordinates; the right pixel xr shows the scene
  // point whose left pixel is xr + k.
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      p.left[size_t(y) * w + x] = uint8_t(std::clamp(s[size_t(y) * (w + 64) + x] + noise(rng), 0, 255));
      p.truth[size_t(y) * w + x] = float(disc(x, y) ? fg : bg);
      const int k = disc(x + fg, y) ? fg : bg;
      p.right[size_t(y) * w + x] = uint8_t(std::clamp(s[size_t(y) * (w + 64) + x + k] + noise(rng), 0, 255));
    }
  return p;
}

std::unique_ptr<Buffer> UploadBytes(const std::shared_ptr<Context>& ctx, const std::vector<uint8_t>& v) {
  auto b = Buffer::Create(ctx, (v.size() + 3) / 4 * 4).value();
  std::vector<uint8_t> padded(v);
  padded.resize((v.size() + 3) / 4 * 4, 0);
  EXPECT_TRUE(b->Upload(padded).ok());
  return b;
}

struct Shape {
  int w, h, d;
  uint32_t strip_rows;
};

// Valid disparities within 1 px of the truth, and how many pixels are valid.
void ExpectPlausible(const std::vector<float>& got, const Pair& p, int w, int d, float dmin, uint64_t seed) {
  size_t valid = 0, close = 0, eligible = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    if (int(i % w) < d + 4) continue;
    ++eligible;
    if (got[i] <= 0) continue;
    ++valid;
    close += std::abs(got[i] - dmin - p.truth[i]) <= 1.f;
  }
  EXPECT_GT(valid, eligible / 2) << "seed " << seed;
  EXPECT_GT(close, valid * 4 / 5) << "seed " << seed;
}

}  // namespace

class CensusSgmTest : public DeviceTest, public ::testing::WithParamInterface<Shape> {};

// Every backend (the shaders under both schedules, the native rows) gives the reference's
// disparities exactly: the method is integer arithmetic through to the 1/16 px result.
TEST_P(CensusSgmTest, MatchesReference) {
  ForEachBackend([&] {
    const Shape sh = GetParam();
    const uint64_t seed = FreshSeed();
    std::mt19937_64 rng(seed);
    const int bg = 3 + int(rng() % 5), fg = std::min(sh.d - 3, bg + 4 + int(rng() % 6));
    const Pair p = MakePair(sh.w, sh.h, bg, fg, seed);
    const SgmProblem pr{uint32_t(sh.w), uint32_t(sh.h), uint32_t(sh.d), 17.f};
    SgmParams params;
    params.strip_rows = sh.strip_rows;
    std::vector<float> ref_l(p.left.size()), ref_r(p.left.size());
    CensusSgm::Reference(p.left.data(), p.right.data(), ref_l.data(), ref_r.data(), pr, params);
    auto op = CensusSgm::Create(ctx, params);
    ASSERT_TRUE(op.ok()) << op.error();
    auto l = UploadBytes(ctx, p.left), r = UploadBytes(ctx, p.right);
    auto ol = PoisonedBuffer(ctx, p.left.size()), orr = PoisonedBuffer(ctx, p.left.size());
    auto s = Stream::Create(ctx).value();
    auto st = op->Record(*s, *l, *r, *ol, *orr, pr);
    ASSERT_TRUE(st.ok()) << st.error();
    st = s->Run();
    ASSERT_TRUE(st.ok()) << st.error();
    const auto got_l = Download(*ol, p.left.size()), got_r = Download(*orr, p.left.size());
    for (size_t i = 0; i < got_l.size(); ++i) {
      ASSERT_EQ(got_l[i], ref_l[i]) << "left pixel " << i % sh.w << "," << i / sh.w << " seed " << seed;
      ASSERT_EQ(got_r[i], ref_r[i]) << "right pixel " << i % sh.w << "," << i / sh.w << " seed " << seed;
    }
    ExpectPlausible(got_l, p, sh.w, sh.d, 17.f, seed);
    EXPECT_GT(std::count_if(got_r.begin(), got_r.end(), [](float v) { return v > 0; }), long(got_r.size() / 3));
  });
}

INSTANTIATE_TEST_SUITE_P(Shapes, CensusSgmTest,
                         ::testing::Values(Shape{133, 37, 24, 0}, Shape{90, 50, 40, 13}, Shape{71, 20, 17, 0}));

// Each CPU path on its own (the build's vectors and AVX-512BW where the CPU has it), over
// disparity counts around the vector widths, with strips.
TEST(CensusSgmCpu, EveryPathMatchesReference) {
  const uint64_t seed = FreshSeed();
  const Shape shapes[] = {{64, 24, 5, 0}, {100, 30, 16, 0}, {120, 41, 37, 0}, {150, 33, 64, 9}, {180, 20, 100, 0}};
  for (SgmIsa isa : {SgmIsa::kBaseline, SgmIsa::kAvx512}) {
    if (!SgmIsaAvailable(isa)) {
      std::printf("[ skipped  ] %s: this CPU has no %s\n", ToString(isa), ToString(isa));
      continue;
    }
    for (const Shape& sh : shapes) {
      const Pair p = MakePair(sh.w, sh.h, 2, std::min(sh.d - 2, 9), seed + sh.d);
      SgmParams params;
      params.strip_rows = sh.strip_rows;
      params.uniqueness = sh.d % 2 ? 5 : 15;
      const SgmProblem pr{uint32_t(sh.w), uint32_t(sh.h), uint32_t(sh.d), 0.f};
      std::vector<float> ref_l(p.left.size()), ref_r(p.left.size());
      std::vector<float> got_l(p.left.size(), NAN), got_r(p.left.size(), NAN);
      CensusSgm::Reference(p.left.data(), p.right.data(), ref_l.data(), ref_r.data(), pr, params);
      ASSERT_TRUE(CensusSgm::Compute(p.left.data(), p.right.data(), got_l.data(), got_r.data(), pr, params, isa).ok());
      for (size_t i = 0; i < got_l.size(); ++i) {
        ASSERT_EQ(got_l[i], ref_l[i]) << ToString(isa) << " D " << sh.d << " pixel " << i << " seed " << seed;
        ASSERT_EQ(got_r[i], ref_r[i]) << ToString(isa) << " D " << sh.d << " right pixel " << i << " seed " << seed;
      }
    }
  }
}

TEST(CensusSgmCpu, RejectsWhatItCannotRun) {
  std::vector<uint8_t> img(64 * 8, 1);
  std::vector<float> out(64 * 8);
  auto run = [&](SgmProblem pr, SgmParams params = {}) {
    return CensusSgm::Compute(img.data(), img.data(), out.data(), out.data(), pr, params);
  };
  EXPECT_NE(run({64, 8, 0}).error().find("disparities"), std::string::npos);
  EXPECT_NE(run({64, 8, 1025}).error().find("1 to 1024"), std::string::npos);
  EXPECT_NE(run({0, 8, 16}).error().find("empty"), std::string::npos);
  SgmParams bad;
  bad.uniqueness = 100;
  EXPECT_NE(run({64, 8, 16}, bad).error().find("uniqueness"), std::string::npos);
  bad = {};
  bad.p1 = 90;
  EXPECT_NE(run({64, 8, 16}, bad).error().find("P1 <= P2"), std::string::npos);
}

}  // namespace pomona::test
