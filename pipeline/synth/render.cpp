#include "pipeline/synth/render.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "pipeline/synth/rng.h"
#include "pipeline/synth/texture.h"

namespace pomona::synth {
namespace {

constexpr int kTile = 32;
constexpr double kNear = 0.005;
constexpr double kInf = std::numeric_limits<double>::infinity();

enum PrimType : uint8_t { kEll, kCap, kLeafP, kTagP };
struct Handle {
  uint8_t type;
  uint16_t index;
};

// Ellipsoid prepared for intersection: unit-sphere space x' = M x, origin maps to oc.
struct PrepEll {
  M3 M;
  V3 oc;
  double ococ;
};

// Screen box of a bounding sphere (conservative: the box of the sphere's bounding cube).
bool SphereBox(const V3& c, double r, const Intrinsics& K, int* x0, int* y0, int* x1, int* y1) {
  if (c.z + r <= kNear) return false;
  if (c.z - r <= kNear) {
    *x0 = 0, *y0 = 0, *x1 = K.width - 1, *y1 = K.height - 1;
    return true;
  }
  const double zn = c.z - r, zf = c.z + r;
  const double ux0 = std::min((c.x - r) / zn, (c.x - r) / zf), ux1 = std::max((c.x + r) / zn, (c.x + r) / zf);
  const double uy0 = std::min((c.y - r) / zn, (c.y - r) / zf), uy1 = std::max((c.y + r) / zn, (c.y + r) / zf);
  const double fx0 = K.cx + K.f * ux0 - 1, fx1 = K.cx + K.f * ux1 + 1;
  const double fy0 = K.cy + K.f * uy0 - 1, fy1 = K.cy + K.f * uy1 + 1;
  if (fx1 < 0 || fy1 < 0 || fx0 > K.width - 1 || fy0 > K.height - 1) return false;
  *x0 = std::max(0, static_cast<int>(std::floor(fx0)));
  *y0 = std::max(0, static_cast<int>(std::floor(fy0)));
  *x1 = std::min(K.width - 1, static_cast<int>(std::ceil(fx1)));
  *y1 = std::min(K.height - 1, static_cast<int>(std::ceil(fy1)));
  return true;
}

inline double HitEllipsoid(const PrepEll& e, const V3& d) {
  const V3 dl = e.M * d;
  const double a = Dot(dl, dl), b = Dot(e.oc, dl), c = e.ococ - 1;
  const double disc = b * b - a * c;
  if (disc < 0) return kInf;
  const double t = (-b - std::sqrt(disc)) / a;
  return t > kNear ? t : kInf;
}

inline double HitCapsule(const Capsule& cp, const V3& d) {
  const V3 ba = cp.b - cp.a, oa = -cp.a;
  const double baba = Dot(ba, ba), bard = Dot(ba, d), baoa = Dot(ba, oa), rdoa = Dot(d, oa), oaoa = Dot(oa, oa);
  const double rdrd = Dot(d, d), r2 = cp.radius * cp.radius;
  const double A = baba * rdrd - bard * bard, B = baba * rdoa - baoa * bard, C = baba * oaoa - baoa * baoa - r2 * baba;
  double y = 0;
  if (A > 1e-18) {
    const double h = B * B - A * C;
    if (h < 0) return kInf;
    const double t = (-B - std::sqrt(h)) / A;
    y = baoa + t * bard;
    if (y > 0 && y < baba) return t > kNear ? t : kInf;
  }
  const V3 oc = y <= 0 ? oa : -cp.b;
  const double b2 = Dot(d, oc), c2 = Dot(oc, oc) - r2, h2 = b2 * b2 - rdrd * c2;
  if (h2 < 0) return kInf;
  const double t = (-b2 - std::sqrt(h2)) / rdrd;
  return t > kNear ? t : kInf;
}

inline double LeafHalfWidth(const Leaf& l, double u) {
  const double s = u / l.length;
  if (s <= 0 || s >= 1) return 0;
  return l.half_width * 2.6 * std::sqrt(s) * (1 - s);  // ovate, widest a third of the way up
}

// Leaf frame coordinates of the ray origin (camera centre) are fixed per view: ol.
inline double HitLeaf(const Leaf& l, const V3& ol, const V3& d, V3* local) {
  const M3& F = l.frame;  // columns u, v, n: local = F^T (x - origin)
  const V3 dl{F.m[0] * d.x + F.m[3] * d.y + F.m[6] * d.z, F.m[1] * d.x + F.m[4] * d.y + F.m[7] * d.z,
              F.m[2] * d.x + F.m[5] * d.y + F.m[8] * d.z};
  const double A = l.curl * dl.x * dl.x + l.fold * dl.y * dl.y;
  const double B = 2 * l.curl * ol.x * dl.x + 2 * l.fold * ol.y * dl.y - dl.z;
  const double C = l.curl * ol.x * ol.x + l.fold * ol.y * ol.y - ol.z;
  double ts[2];
  int n = 0;
  if (std::fabs(A) < 1e-12) {
    if (std::fabs(B) < 1e-15) return kInf;
    ts[n++] = -C / B;
  } else {
    const double disc = B * B - 4 * A * C;
    if (disc < 0) return kInf;
    const double s = std::sqrt(disc);
    double t0 = (-B - s) / (2 * A), t1 = (-B + s) / (2 * A);
    if (t0 > t1) std::swap(t0, t1);
    ts[n++] = t0;
    ts[n++] = t1;
  }
  for (int i = 0; i < n; ++i) {
    const double t = ts[i];
    if (t <= kNear) continue;
    const V3 p = ol + dl * t;
    if (p.x <= 0 || p.x >= l.length) continue;
    if (std::fabs(p.y) > LeafHalfWidth(l, p.x)) continue;
    *local = p;
    return t;
  }
  return kInf;
}

inline double HitTag(const TagCard& g, const V3& d, double* cx, double* cy) {
  const V3 n = g.frame.Col(2);
  const double dn = Dot(d, n);
  if (std::fabs(dn) < 1e-12) return kInf;
  const double t = Dot(g.centre, n) / dn;
  if (t <= kNear) return kInf;
  const V3 q = d * t - g.centre;
  const double half = 0.5 * g.cells;
  const double x = Dot(q, g.frame.Col(0)) / g.cell + half, y = Dot(q, g.frame.Col(1)) / g.cell + half;
  if (x < 0 || y < 0 || x >= g.cells || y >= g.cells) return kInf;
  *cx = x, *cy = y;
  return t;
}

V3 Albedo(const Material& m, const V3& q) {
  switch (m.pattern) {
    case 1: {  // fruit: blush patches + lenticel dots, q on the unit sphere
      const double blush = std::clamp((Fbm2(q * (2.2 * m.texture_scale), m.seed) - 0.45) * 2.2, 0.0, 1.0);
      V3 c = m.albedo + (m.albedo2 - m.albedo) * blush;
      const double fine = Noise3(q * 38.0, m.seed + 5);
      if (fine > 0.8) c = c * 1.25;
      return c * (0.9 + 0.2 * Noise3(q * 9.0, m.seed + 9));
    }
    case 2: {  // leaf: q = (u, v, n) in metres; midrib and lateral veins lighter
      const double av = std::fabs(q.y);
      double vein = av < 0.0007 ? 1.0 : 0.0;
      const double lat = (q.x - av * 1.2) / 0.006;
      if (lat - std::floor(lat) < 0.08) vein = std::max(vein, 0.6);
      V3 c = m.albedo * (0.8 + 0.4 * Fbm2(V3{q.x * 400, q.y * 400, 0}, m.seed));
      return c + (m.albedo2 - c) * vein;
    }
    case 3: {  // bark
      const double n = Fbm2(q * (900.0 * m.texture_scale), m.seed);
      return m.albedo + (m.albedo2 - m.albedo) * n;
    }
    default:  // one octave: this also textures the background, i.e. most pixels
      return m.albedo * (0.6 + 0.8 * Noise3(q * (60.0 * m.texture_scale), m.seed));
  }
}

}  // namespace

double CastRay(const Scene& s, const V3& d) {
  double best = kInf;
  for (const auto& e : s.ellipsoids) {
    M3 Rt = e.rot.T();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) Rt.m[3 * r + c] /= (r == 0 ? e.semi.x : r == 1 ? e.semi.y : e.semi.z);
    PrepEll pe{Rt, -(Rt * e.centre), 0};
    pe.ococ = Dot(pe.oc, pe.oc);
    best = std::min(best, HitEllipsoid(pe, d));
  }
  for (const auto& c : s.capsules) best = std::min(best, HitCapsule(c, d));
  for (const auto& l : s.leaves) {
    V3 loc;
    best = std::min(best, HitLeaf(l, l.frame.T() * (-l.origin), d, &loc));
  }
  return best;
}

RenderResult Render(const Scene& s, const Intrinsics& K, const ShadingParams& sp, int num_fruitlets) {
  RenderResult out;
  out.image.create(K.height, K.width);
  out.depth.create(K.height, K.width);
  out.object.create(K.height, K.width);
  out.unoccluded.assign(num_fruitlets, 0);

  std::vector<PrepEll> ells(s.ellipsoids.size());
  for (size_t i = 0; i < s.ellipsoids.size(); ++i) {
    const auto& e = s.ellipsoids[i];
    M3 Rt = e.rot.T();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) Rt.m[3 * r + c] /= (r == 0 ? e.semi.x : r == 1 ? e.semi.y : e.semi.z);
    ells[i].M = Rt;
    ells[i].oc = -(Rt * e.centre);
    ells[i].ococ = Dot(ells[i].oc, ells[i].oc);
  }
  std::vector<V3> leaf_ol(s.leaves.size());
  for (size_t i = 0; i < s.leaves.size(); ++i) leaf_ol[i] = s.leaves[i].frame.T() * (-s.leaves[i].origin);

  // Bin primitives into tiles by their screen bounds.
  const int tw = (K.width + kTile - 1) / kTile, th = (K.height + kTile - 1) / kTile;
  std::vector<std::vector<Handle>> tiles(static_cast<size_t>(tw) * th);
  auto bin = [&](uint8_t type, size_t index, const V3& c, double r) {
    int x0, y0, x1, y1;
    if (!SphereBox(c, r, K, &x0, &y0, &x1, &y1)) return;
    for (int ty = y0 / kTile; ty <= y1 / kTile; ++ty)
      for (int tx = x0 / kTile; tx <= x1 / kTile; ++tx) tiles[ty * tw + tx].push_back({type, static_cast<uint16_t>(index)});
  };
  for (size_t i = 0; i < s.ellipsoids.size(); ++i) {
    const auto& e = s.ellipsoids[i];
    bin(kEll, i, e.centre, std::max({e.semi.x, e.semi.y, e.semi.z}));
  }
  for (size_t i = 0; i < s.capsules.size(); ++i) {
    const auto& c = s.capsules[i];
    bin(kCap, i, (c.a + c.b) * 0.5, 0.5 * Norm(c.b - c.a) + c.radius);
  }
  for (size_t i = 0; i < s.leaves.size(); ++i) {
    const auto& l = s.leaves[i];
    const double sag = std::fabs(l.curl) * l.length * l.length + std::fabs(l.fold) * l.half_width * l.half_width;
    bin(kLeafP, i, l.origin + l.frame.Col(0) * (0.5 * l.length), std::hypot(0.5 * l.length, l.half_width) + sag);
  }
  for (size_t i = 0; i < s.tags.size(); ++i) bin(kTagP, i, s.tags[i].centre, 0.72 * s.tags[i].cells * s.tags[i].cell);

  const double inv_f = 1.0 / K.f, ref2 = sp.flash_ref_dist * sp.flash_ref_dist;
  const V3 bg_n = s.background.normal;
  const double bg_d = Dot(s.background.point, bg_n);
  // Linear -> 8-bit sRGB-like curve through a table (the hot loop does no pow for it).
  static const std::vector<float> kGamma = [] {
    std::vector<float> g(4097);
    for (int i = 0; i <= 4096; ++i) g[i] = static_cast<float>(255.0 * std::pow(i / 4096.0, 1 / 2.2));
    return g;
  }();
  auto to8 = [&](double v) { return kGamma[static_cast<int>(std::clamp(v, 0.0, 1.0) * 4096.0)]; };

  for (int ty = 0; ty < th; ++ty) {
    for (int tx = 0; tx < tw; ++tx) {
      const auto& list = tiles[ty * tw + tx];
      const int y_end = std::min(K.height, (ty + 1) * kTile), x_end = std::min(K.width, (tx + 1) * kTile);
      for (int y = ty * kTile; y < y_end; ++y) {
        Rng noise(sp.noise_seed, static_cast<uint64_t>(y) * 4096 + tx);
        cv::Vec3b* img_row = out.image.ptr<cv::Vec3b>(y);
        float* depth_row = out.depth.ptr<float>(y);
        uint8_t* obj_row = out.object.ptr<uint8_t>(y);
        for (int x = tx * kTile; x < x_end; ++x) {
          const V3 d{(x - K.cx) * inv_f, (y - K.cy) * inv_f, 1.0};
          double best = kInf;
          int best_i = -1;
          uint8_t best_type = 0;
          V3 leaf_local;
          double tag_x = 0, tag_y = 0;
          uint64_t counted = 0;  // fruitlets already counted as unoccluded here (body and lobes are one fruitlet)
          for (const Handle& h : list) {
            double t;
            switch (h.type) {
              case kEll: {
                t = HitEllipsoid(ells[h.index], d);
                const int obj = s.ellipsoids[h.index].object;
                if (t < kInf && obj >= kFruitletBase) {
                  const int k = obj - kFruitletBase;
                  const uint64_t bit = k < 64 ? uint64_t{1} << k : 0;
                  if (!(counted & bit)) ++out.unoccluded[k];
                  counted |= bit;
                }
                break;
              }
              case kCap: t = HitCapsule(s.capsules[h.index], d); break;
              case kLeafP: {
                V3 loc;
                t = HitLeaf(s.leaves[h.index], leaf_ol[h.index], d, &loc);
                if (t < best) leaf_local = loc;
                break;
              }
              default: {
                double gx, gy;
                t = HitTag(s.tags[h.index], d, &gx, &gy);
                if (t < best) tag_x = gx, tag_y = gy;
              }
            }
            if (t < best) best = t, best_i = h.index, best_type = h.type;
          }
          // Shade the first hit (the background plane when nothing else is met).
          V3 n, albedo;
          double spec = 0, shin = 1;
          int obj = kBackground;
          if (best_i < 0) {
            const double dn = Dot(d, bg_n);
            best = dn < -1e-9 ? bg_d / dn : 50.0;
            if (best <= 0) best = 50.0;
            n = bg_n;
            albedo = Albedo(s.background.mat, d * best);
          } else if (best_type == kEll) {
            const auto& e = s.ellipsoids[best_i];
            const V3 q = ells[best_i].oc + ells[best_i].M * d * best;  // on the unit sphere
            const V3 g{q.x / e.semi.x, q.y / e.semi.y, q.z / e.semi.z};
            n = Normalize(e.rot * g);
            albedo = Albedo(e.mat, q);
            spec = e.mat.specular, shin = e.mat.shininess, obj = e.object;
          } else if (best_type == kCap) {
            const auto& c = s.capsules[best_i];
            const V3 p = d * best, ba = c.b - c.a;
            const double h = std::clamp(Dot(p - c.a, ba) / Dot(ba, ba), 0.0, 1.0);
            n = Normalize(p - (c.a + ba * h));
            albedo = Albedo(c.mat, p - c.a);
            spec = c.mat.specular, shin = c.mat.shininess, obj = c.object;
          } else if (best_type == kLeafP) {
            const auto& l = s.leaves[best_i];
            n = Normalize(l.frame * V3{-2 * l.curl * leaf_local.x, -2 * l.fold * leaf_local.y, 1.0});
            albedo = Albedo(l.mat, leaf_local);
            spec = l.mat.specular, shin = l.mat.shininess, obj = l.object;
          } else {
            const auto& g = s.tags[best_i];
            n = g.frame.Col(2);
            const bool white = g.white[static_cast<int>(tag_y) * g.cells + static_cast<int>(tag_x)];
            const double a = white ? 0.82 : 0.035;
            albedo = {a, a, a};
            spec = 0.03, shin = 8, obj = kTag;
          }
          if (Dot(n, d) > 0) n = -n;  // two-sided surfaces face the viewer
          const V3 p = d * best;
          V3 l = s.light - p;
          const double dist2 = Dot(l, l);
          l = l * (1.0 / std::sqrt(dist2));
          const double ndl = std::max(0.0, Dot(n, l));
          const double fall = ref2 / dist2;
          double highlight = 0;
          if (spec > 0 && ndl > 0) {
            const V3 hv = Normalize(l + Normalize(-p));
            highlight = spec * std::pow(std::max(0.0, Dot(n, hv)), shin);
          }
          const double k = sp.exposure * fall * ndl;
          const V3 rgb{k * albedo.x + sp.exposure * fall * highlight + sp.ambient * albedo.x,
                       k * albedo.y + sp.exposure * fall * highlight + sp.ambient * albedo.y,
                       k * albedo.z + sp.exposure * fall * highlight + sp.ambient * albedo.z};
          // Sensor noise: approximately Gaussian (Irwin-Hall of 4 uniforms), sd grows with signal.
          cv::Vec3b px;
          const double chan[3] = {rgb.z, rgb.y, rgb.x};  // BGR
          for (int c = 0; c < 3; ++c) {
            const double v = to8(chan[c]);
            const uint64_t r = noise.Next();
            const double g = ((r & 0xffff) + ((r >> 16) & 0xffff) + ((r >> 32) & 0xffff) + (r >> 48)) * (1.0 / 65536.0) - 2.0;
            const double sd = sp.noise_sd + sp.noise_shot * std::sqrt(v);
            px[c] = static_cast<uint8_t>(std::clamp(v + g * 1.7320508 * sd + 0.5, 0.0, 255.0));
          }
          img_row[x] = px;
          depth_row[x] = static_cast<float>(best);
          obj_row[x] = static_cast<uint8_t>(obj);
        }
      }
    }
  }
  return out;
}

}  // namespace pomona::synth
