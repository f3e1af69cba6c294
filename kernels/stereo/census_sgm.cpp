#include "kernels/stereo/census_sgm.h"

#include <algorithm>
#include <string>

#include "runtime/schedule.h"

namespace pomona {

namespace {

struct CensusPush {
  uint32_t w, h;
  static constexpr const char* kFields = "w h";
};
struct PathPush {
  uint32_t w, h, d, p1, p2, dir, warm, first, rows, ad_cap, adaptive_p2;
  static constexpr const char* kFields = "w h d p1 p2 dir warm first rows ad_cap adaptive_p2";
};
struct SelectPush {
  uint32_t w, d, first, rows, uniqueness;
  float min_disparity;
  static constexpr const char* kFields = "w d first rows uniqueness min_disparity";
};
struct RightPush {
  uint32_t w, d, first, rows;
  float min_disparity;
  static constexpr const char* kFields = "w d first rows min_disparity";
};

uint32_t Words(uint32_t d) { return (d + 1) / 2; }

}  // namespace

const char* ToString(SgmIsa isa) { return isa == SgmIsa::kAvx512 ? "avx512bw" : "baseline"; }

Status CensusSgm::Check(const SgmProblem& pr, const SgmParams& params) {
  if (pr.w == 0 || pr.h == 0) return Fail("census_sgm: empty image");
  if (pr.disparities == 0 || pr.disparities > kMaxDisparities)
    return Fail("census_sgm: " + std::to_string(pr.disparities) + " disparities; 1 to " +
                std::to_string(kMaxDisparities) + " are supported");
  if (params.uniqueness > 99) return Fail("census_sgm: uniqueness is a percentage below 100");
  if (params.ad_cap > 64) return Fail("census_sgm: ad_cap is at most 64");
  if (params.p1 > 255 || params.p2 > 255 || params.p1 > params.p2)
    return Fail("census_sgm: penalties must satisfy P1 <= P2 <= 255");
  if (uint64_t{pr.w} * Words(pr.disparities) * 4 > kMaxStripBytes)
    return Fail("census_sgm: one row of path sums exceeds a strip (width x disparities too large)");
  return {};
}

std::vector<SgmStrip> CensusSgm::Plan(const SgmProblem& pr, const SgmParams& params) {
  const uint64_t row_bytes = uint64_t{pr.w} * Words(pr.disparities) * 4;
  uint32_t rows = uint32_t(std::min<uint64_t>(pr.h, kMaxStripBytes / std::max<uint64_t>(row_bytes, 1)));
  if (params.strip_rows) rows = std::min(rows, params.strip_rows);
  rows = std::max(rows, 1u);
  std::vector<SgmStrip> out;
  for (uint32_t y = 0; y < pr.h; y += rows)
    out.push_back({y > kWarmRows ? y - kWarmRows : 0, y, std::min(rows, pr.h - y)});
  return out;
}

void CensusSgm::Census(const uint8_t* img, uint32_t w, uint32_t h, uint32_t* codes) {
  static constexpr auto kOff = Offsets();
  const int W = int(w), H = int(h);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      uint32_t c = 0;
      for (uint32_t i = 0; i < kCensusBits; ++i) {
        const int dx = kOff[i][0], dy = kOff[i][1];
        const int xa = std::clamp(x + dx, 0, W - 1), ya = std::clamp(y + dy, 0, H - 1);
        const int xb = std::clamp(x - dx, 0, W - 1), yb = std::clamp(y - dy, 0, H - 1);
        c |= uint32_t(img[ya * W + xa] > img[yb * W + xb]) << i;
      }
      codes[y * W + x] = c;
    }
}

void CensusSgm::Reference(const uint8_t* left, const uint8_t* right, float* out_left, float* out_right,
                          const SgmProblem& pr, const SgmParams& params) {
  const int W = int(pr.w), H = int(pr.h), D = int(pr.disparities);
  std::vector<uint32_t> cl(size_t(W) * H), cr(size_t(W) * H);
  Census(left, pr.w, pr.h, cl.data());
  Census(right, pr.w, pr.h, cr.data());
  std::fill(out_left, out_left + size_t(W) * H, 0.f);
  for (const SgmStrip& st : Plan(pr, params)) {
    const int y0 = int(st.warm), n = int(st.first + st.rows) - y0;
    auto at = [&](int x, int y, int k) { return (size_t(y - y0) * W + x) * D + k; };
    std::vector<int> C(size_t(n) * W * D), S(C.size(), 0), L(C.size());
    for (int y = y0; y < y0 + n; ++y)
      for (int x = 0; x < W; ++x)
        for (int k = 0; k < D; ++k)
          C[at(x, y, k)] = k <= x ? __builtin_popcount(cl[y * W + x] ^ cr[y * W + x - k]) +
                                        std::min(std::abs(int(left[y * W + x]) - int(right[y * W + x - k])),
                                                 int(params.ad_cap)) / 4
                                  : int(MaxCost(params));
    // Path r = (dx, dy): L at p from L at p - r when p - r lies in the strip, in raster order
    // (right->left in reverse).
    const int dirs[5][2] = {{1, 0}, {-1, 0}, {0, 1}, {1, 1}, {-1, 1}};
    for (const auto& r : dirs) {
      const bool horizontal = r[1] == 0;
      for (int yi = 0; yi < n; ++yi) {
        const int y = y0 + yi;
        if (horizontal && y < int(st.first)) continue;  // rows above the strip only warm the others
        for (int xi = 0; xi < W; ++xi) {
          const int x = r[0] < 0 ? W - 1 - xi : xi;
          const int px = x - r[0], py = y - r[1];
          const bool enter = px < 0 || px >= W || py < y0;
          int m = 0;
          if (!enter) {
            m = L[at(px, py, 0)];
            for (int k = 1; k < D; ++k) m = std::min(m, L[at(px, py, k)]);
          }
          for (int k = 0; k < D; ++k) {
            const int c = C[at(x, y, k)];
            if (enter) {
              L[at(x, y, k)] = c;
              continue;
            }
            const int p2 = int(P2At(params, left[y * W + x], left[py * W + px]));
            int best = std::min(L[at(px, py, k)], m + p2);
            if (k > 0) best = std::min(best, L[at(px, py, k - 1)] + int(params.p1));
            if (k + 1 < D) best = std::min(best, L[at(px, py, k + 1)] + int(params.p1));
            L[at(x, y, k)] = c + best - m;
          }
        }
      }
      for (int y = int(st.first); y < y0 + n; ++y)
        for (int x = 0; x < W; ++x)
          for (int k = 0; k < D; ++k) S[at(x, y, k)] += L[at(x, y, k)];
    }
    for (int y = int(st.first); y < y0 + n; ++y)
      for (int xr = 0; xr < W; ++xr) {
        int best = 0;
        for (int k = 1; k < D && xr + k < W; ++k)
          if (S[at(xr + k, y, k)] < S[at(xr + best, y, best)]) best = k;
        out_right[size_t(y) * W + xr] = float(best) + pr.min_disparity;
      }
    for (int y = int(st.first); y < y0 + n; ++y)
      for (int x = D - 1; x < W; ++x) {
        const int* s = &S[at(x, y, 0)];
        int best = 0;
        for (int k = 1; k < D; ++k)
          if (s[k] < s[best]) best = k;
        bool unique = true;
        for (int k = 0; k < D; ++k)
          if (std::abs(k - best) > 1 && uint32_t(s[k]) * (100 - params.uniqueness) < uint32_t(s[best]) * 100) unique = false;
        if (!unique) continue;
        const int lo = best > 0 ? s[best - 1] : 0, hi = best + 1 < D ? s[best + 1] : 0;
        out_left[size_t(y) * W + x] = Disparity(best, lo, s[best], hi, D, pr.min_disparity);
      }
  }
}

Result<CensusSgm> CensusSgm::Create(std::shared_ptr<Context> ctx, const SgmParams& params) {
  CensusSgm op;
  op.ctx_ = ctx;
  op.params_ = params;
  POMONA_TRY(Check({1, 1, 1, 0.f}, params));
  if (ctx->native()) return op;
  // A path's workgroup holds one scanline, DPI disparities an invocation: fewer, wider
  // invocations on a CPU driver (each runs the workgroup's lanes as SIMD), more on a GPU.
  op.wg_ = ctx->gpu_schedule() ? WorkgroupLimit(*ctx, 64) : 16;
  op.dpi_ = (kMaxDisparities + op.wg_ - 1) / op.wg_;
  op.dpi_ += op.dpi_ & 1u;  // whole uint16 pairs per invocation
  const Launch launch = LaunchFor(*ctx, {op.select_wg_, op.select_per_});
  op.select_wg_ = launch.wg, op.select_per_ = launch.per;
  POMONA_ASSIGN(op.census_, Kernel::Create(ctx, KernelSpec::For<CensusPush>("census_sgm_census", 2, {64u, 4u})));
  POMONA_ASSIGN(op.path_, Kernel::Create(ctx, KernelSpec::For<PathPush>("census_sgm_path", 5, {op.wg_, op.dpi_})));
  POMONA_ASSIGN(op.select_, Kernel::Create(ctx, KernelSpec::For<SelectPush>("census_sgm_select", 2,
                                                                             {op.select_wg_, op.select_per_})));
  POMONA_ASSIGN(op.right_, Kernel::Create(ctx, KernelSpec::For<RightPush>("census_sgm_right", 2,
                                                                          {op.select_wg_, op.select_per_})));
  return op;
}

Status CensusSgm::Record(Stream& s, const Buffer& left, const Buffer& right, Buffer& out_left, Buffer& out_right,
                         const SgmProblem& pr) const {
  POMONA_TRY(Check(pr, params_));
  const uint64_t n = uint64_t{pr.w} * pr.h;
  if (left.bytes() < n || right.bytes() < n || out_left.bytes() < n * 4 || out_right.bytes() < n * 4)
    return Fail("census_sgm: buffers smaller than the images");
  if (s.native()) {
    const uint8_t* L = HostPtr<const uint8_t>(left);
    const uint8_t* R = HostPtr<const uint8_t>(right);
    float* OL = HostPtr<float>(out_left);
    float* OR = HostPtr<float>(out_right);
    const SgmParams params = params_;
    s.Host([=] { (void)Compute(L, R, OL, OR, pr, params); }, "census_sgm");
    return {};
  }
  if (n * 4 > ctx_->caps().max_storage_buffer_range) return Fail("census_sgm: the image exceeds one binding");
  const auto strips = Plan(pr, params_);
  uint32_t max_rows = 0;
  for (const auto& st : strips) max_rows = std::max(max_rows, st.rows);
  const uint64_t words = Words(pr.disparities);
  // Scratch: both images' census codes and the strip's path sums (uint16 pairs).
  POMONA_ASSIGN(std::shared_ptr<Buffer> codes_l, Buffer::Create(ctx_, n * 4));
  POMONA_ASSIGN(std::shared_ptr<Buffer> codes_r, Buffer::Create(ctx_, n * 4));
  POMONA_ASSIGN(std::shared_ptr<Buffer> sums, Buffer::Create(ctx_, uint64_t{max_rows} * pr.w * words * 4));
  s.Keep(codes_l), s.Keep(codes_r), s.Keep(sums);
  const uint64_t census_group = 64 * 4;
  const CensusPush cp{pr.w, pr.h};
  s.Dispatch(*census_, {BufferView(left), BufferView(*codes_l)}, cp, DispatchGroups(n, census_group), 1, 1,
             "census_sgm_census");
  s.Dispatch(*census_, {BufferView(right), BufferView(*codes_r)}, cp, DispatchGroups(n, census_group), 1, 1,
             "census_sgm_census");
  const uint64_t per_group = uint64_t{select_wg_} * select_per_;
  for (const SgmStrip& st : strips) {
    const uint32_t strip_h = st.first + st.rows - st.warm;
    for (uint32_t dir = 0; dir < 5; ++dir) {
      const uint32_t lines = dir < 2 ? st.rows : dir == 2 ? pr.w : pr.w + strip_h - 1;
      const PathPush pp{pr.w,    pr.h,     pr.disparities, params_.p1,     params_.p2,
                        dir,     st.warm,  st.first,       st.rows,        params_.ad_cap,
                        params_.adaptive_p2 ? 1u : 0u};
      s.Dispatch(*path_, {BufferView(*codes_l), BufferView(*codes_r), BufferView(left), BufferView(right), BufferView(*sums)},
                 pp, lines, 1, 1, "census_sgm_path");
    }
    const SelectPush sp{pr.w, pr.disparities, st.first, st.rows, params_.uniqueness, pr.min_disparity};
    s.Dispatch(*select_, {BufferView(*sums), BufferView(out_left)}, sp,
               DispatchGroups(uint64_t{st.rows} * pr.w, per_group), 1, 1, "census_sgm_select");
    const RightPush rp{pr.w, pr.disparities, st.first, st.rows, pr.min_disparity};
    s.Dispatch(*right_, {BufferView(*sums), BufferView(out_right)}, rp,
               DispatchGroups(uint64_t{st.rows} * pr.w, per_group), 1, 1, "census_sgm_right");
  }
  return {};
}

}  // namespace pomona
