#include "pipeline/growth/diameter.h"
#include "pipeline/growth/stats.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace pomona {
namespace {

using V3 = Eigen::Vector3d;

struct Cap {
  std::vector<V3> p;  // mm, eye at the origin
  V3 centroid = V3::Zero(), ray = V3::UnitZ();
  double lateral_r = 0;  // the rim: the largest distance of a point from the ray through the centroid
};

Cap MakeCap(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3f& eye) {
  Cap c;
  c.p.reserve(points.size());
  for (const auto& q : points) c.p.push_back((q - eye).cast<double>() * 1e3);
  for (const auto& q : c.p) c.centroid += q;
  c.centroid /= static_cast<double>(c.p.size());
  c.ray = c.centroid.norm() > 0 ? V3(c.centroid.normalized()) : V3::UnitZ();
  std::vector<double> rho;
  for (const auto& q : c.p) {
    const V3 d = q - c.centroid;
    rho.push_back((d - c.ray * d.dot(c.ray)).norm());
  }
  c.lateral_r = *std::max_element(rho.begin(), rho.end());
  return c;
}

// Algebraic sphere: |p|^2 = 2 c.p + k.
bool KasaFit(const std::vector<V3>& p, V3* centre, double* r) {
  Eigen::MatrixXd A(p.size(), 4);
  Eigen::VectorXd b(p.size());
  const V3 m = [&] {
    V3 s = V3::Zero();
    for (const auto& q : p) s += q;
    return V3(s / p.size());
  }();
  for (size_t i = 0; i < p.size(); ++i) {
    const V3 q = p[i] - m;  // centred for conditioning
    A.row(i) << 2 * q.x(), 2 * q.y(), 2 * q.z(), 1;
    b(i) = q.squaredNorm();
  }
  const Eigen::Vector4d x = A.colPivHouseholderQr().solve(b);
  const V3 c(x(0), x(1), x(2));
  const double r2 = x(3) + c.squaredNorm();
  if (!(r2 > 0) || !std::isfinite(r2)) return false;
  *centre = c + m;
  *r = std::sqrt(r2);
  return true;
}

struct SphereFit {
  V3 c;
  double r = 0;
};

// Levenberg-Marquardt on Huber-weighted geometric residuals plus the two priors.
SphereFit Refine(const Cap& cap, const std::vector<char>& use, SphereFit x, const DiameterOptions& o) {
  const double w_prior = o.prior_weight;
  auto cost = [&](const SphereFit& s) {
    double e = 0;
    for (size_t i = 0; i < cap.p.size(); ++i) {
      if (!use[i]) continue;
      const double r = (cap.p[i] - s.c).norm() - s.r, a = std::abs(r);
      e += a <= o.huber_mm ? 0.5 * r * r : o.huber_mm * (a - 0.5 * o.huber_mm);
    }
    const V3 d = s.c - cap.centroid;
    const V3 perp = d - cap.ray * d.dot(cap.ray);
    e += 0.5 * w_prior * (perp.squaredNorm() + (s.r - cap.lateral_r) * (s.r - cap.lateral_r));
    return e;
  };
  double lambda = 1e-3, e0 = cost(x);
  for (int it = 0; it < 50; ++it) {
    Eigen::Matrix4d H = Eigen::Matrix4d::Zero();
    Eigen::Vector4d g = Eigen::Vector4d::Zero();
    for (size_t i = 0; i < cap.p.size(); ++i) {
      if (!use[i]) continue;
      const V3 d = cap.p[i] - x.c;
      const double n = d.norm();
      if (n <= 1e-9) continue;
      const double r = n - x.r, a = std::abs(r);
      const double w = a <= o.huber_mm ? 1 : o.huber_mm / a;
      Eigen::Vector4d J;
      J << -d / n, -1;
      H += w * J * J.transpose();
      g += w * J * r;
    }
    // Priors: perp(c - centroid) and r - lateral_r.
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - cap.ray * cap.ray.transpose();
    const V3 perp = P * (x.c - cap.centroid);
    H.topLeftCorner<3, 3>() += w_prior * P;
    g.head<3>() += w_prior * P * perp;
    H(3, 3) += w_prior;
    g(3) += w_prior * (x.r - cap.lateral_r);
    bool improved = false;
    for (int k = 0; k < 10 && !improved; ++k) {
      Eigen::Matrix4d Hd = H;
      Hd.diagonal() *= 1 + lambda;
      Hd.diagonal().array() += 1e-9;
      const Eigen::Vector4d step = Hd.ldlt().solve(-g);
      SphereFit y{x.c + step.head<3>(), x.r + step(3)};
      const double e1 = y.r > 0 ? cost(y) : INFINITY;
      if (e1 < e0) {
        const double rel = (e0 - e1) / std::max(e0, 1e-12);
        x = y, e0 = e1, lambda = std::max(lambda * 0.3, 1e-7), improved = true;
        if (rel < 1e-10 || step.norm() < 1e-7) return x;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  return x;
}

DiameterEstimate FitSphere(const Cap& cap, const DiameterOptions& o) {
  DiameterEstimate e;
  e.points = cap.p.size();
  SphereFit x;
  double r = 0;
  V3 c;
  const bool kasa = KasaFit(cap.p, &c, &r);
  const bool behind = kasa && (c - cap.centroid).dot(cap.ray) > 0;
  const bool plausible = kasa && 2 * r >= o.min_diameter_mm && 2 * r <= o.max_diameter_mm && r < 3 * cap.lateral_r;
  if (behind && plausible) {
    x = {c, r};
  } else {
    x = {cap.centroid + cap.ray * cap.lateral_r, cap.lateral_r};
  }
  std::vector<char> use(cap.p.size(), 1);
  x = Refine(cap, use, x, o);
  // Trim the outliers (3 robust sigmas) and refit once.
  std::vector<double> res(cap.p.size()), absres(cap.p.size());
  for (size_t i = 0; i < cap.p.size(); ++i) res[i] = (cap.p[i] - x.c).norm() - x.r;
  const double med = UpperMedian(res);
  for (size_t i = 0; i < res.size(); ++i) absres[i] = std::abs(res[i] - med);
  const double sigma = std::max(1.4826 * UpperMedian(absres), 0.02);
  size_t kept = 0;
  for (size_t i = 0; i < res.size(); ++i) kept += use[i] = std::abs(res[i] - med) <= o.trim_sigmas * sigma;
  if (kept >= o.min_points && kept < cap.p.size()) x = Refine(cap, use, x, o);
  double ss = 0;
  for (size_t i = 0; i < cap.p.size(); ++i)
    if (use[i]) ss += std::pow((cap.p[i] - x.c).norm() - x.r, 2);
  e.kept = kept;
  e.rms_mm = std::sqrt(ss / std::max<size_t>(kept, 1));
  e.diameter_mm = 2 * x.r;
  e.centre_m = x.c * 1e-3;
  e.ok = std::isfinite(e.diameter_mm) && e.diameter_mm >= o.min_diameter_mm && e.diameter_mm <= o.max_diameter_mm;
  if (!e.ok) e.why = "sphere fit out of range (" + std::to_string(e.diameter_mm) + " mm)";
  return e;
}

// Spheroid (ellipsoid of revolution): centre, axis (two angles), equatorial semi-axis a and
// polar/equatorial log-ratio eta; residual (|M (p - c)| - 1) * a, the distance to the surface
// to first order. Started from the sphere with a small elongation along several axes.
struct Spheroid {
  Eigen::Matrix<double, 7, 1> x;  // cx cy cz theta phi log(a) eta
  V3 centre() const { return x.head<3>(); }
  V3 axis() const { return {std::sin(x(3)) * std::cos(x(4)), std::sin(x(3)) * std::sin(x(4)), std::cos(x(3))}; }
  double a() const { return std::exp(x(5)); }
  double residual(const V3& p) const {
    const V3 q = p - centre(), u = axis();
    const double z = q.dot(u), rho2 = std::max(0.0, q.squaredNorm() - z * z);
    const double A = a(), C = A * std::exp(x(6));
    return (std::sqrt(rho2 / (A * A) + z * z / (C * C)) - 1) * A;
  }
};

Spheroid RefineSpheroid(const Cap& cap, const std::vector<char>& use, Spheroid s, const DiameterOptions& o, double* cost_out) {
  const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - cap.ray * cap.ray.transpose();
  // Residual vector: Huber-weighted point residuals (IRLS) plus priors on the centre (towards
  // the ray), the size (towards the cap's lateral radius) and the elongation (towards 0).
  auto residuals = [&](const Spheroid& t, const std::vector<double>& w, Eigen::VectorXd* r) {
    r->resize(cap.p.size() + 5);
    for (size_t i = 0; i < cap.p.size(); ++i) (*r)(i) = use[i] ? std::sqrt(w[i]) * t.residual(cap.p[i]) : 0;
    const double sw = std::sqrt(o.prior_weight);
    const V3 perp = P * (t.centre() - cap.centroid);
    (*r)(cap.p.size() + 0) = sw * perp.x();
    (*r)(cap.p.size() + 1) = sw * perp.y();
    (*r)(cap.p.size() + 2) = sw * perp.z();
    (*r)(cap.p.size() + 3) = sw * (t.a() - cap.lateral_r);
    (*r)(cap.p.size() + 4) = sw * t.x(6) * cap.lateral_r;  // eta in mm of radius
  };
  auto huber_w = [&](const Spheroid& t) {
    std::vector<double> w(cap.p.size(), 1);
    for (size_t i = 0; i < cap.p.size(); ++i) {
      const double a = std::abs(t.residual(cap.p[i]));
      w[i] = a <= o.huber_mm ? 1 : o.huber_mm / a;
    }
    return w;
  };
  double lambda = 1e-3;
  Eigen::VectorXd r0, r1;
  std::vector<double> w = huber_w(s);
  residuals(s, w, &r0);
  for (int it = 0; it < 40; ++it) {
    Eigen::MatrixXd J(r0.size(), 7);
    for (int k = 0; k < 7; ++k) {
      Spheroid a = s, b = s;
      const double h = k < 3 ? 1e-4 : 1e-5;
      a.x(k) += h, b.x(k) -= h;
      Eigen::VectorXd ra, rb;
      residuals(a, w, &ra);
      residuals(b, w, &rb);
      J.col(k) = (ra - rb) / (2 * h);
    }
    const Eigen::Matrix<double, 7, 7> H = J.transpose() * J;
    const Eigen::Matrix<double, 7, 1> g = J.transpose() * r0;
    bool improved = false;
    for (int k = 0; k < 10 && !improved; ++k) {
      Eigen::Matrix<double, 7, 7> Hd = H;
      Hd.diagonal() *= 1 + lambda;
      Hd.diagonal().array() += 1e-9;
      Spheroid t = s;
      t.x += Hd.ldlt().solve(-g);
      residuals(t, w, &r1);
      if (r1.squaredNorm() < r0.squaredNorm()) {
        const double rel = (r0.squaredNorm() - r1.squaredNorm()) / std::max(r0.squaredNorm(), 1e-12);
        s = t, lambda = std::max(lambda * 0.3, 1e-7), improved = true;
        w = huber_w(s);
        residuals(s, w, &r0);
        if (rel < 1e-9) it = 1000;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  if (cost_out) *cost_out = r0.squaredNorm();
  return s;
}

DiameterEstimate FitSpheroid(const Cap& cap, const DiameterOptions& o) {
  DiameterEstimate sphere = FitSphere(cap, o);
  if (!sphere.ok) return sphere;
  const V3 c0 = sphere.centre_m * 1e3;
  std::vector<char> use(cap.p.size(), 1);
  // Trim as the sphere fit did.
  std::vector<double> res(cap.p.size()), dev(cap.p.size());
  const double r0 = sphere.diameter_mm / 2;
  for (size_t i = 0; i < cap.p.size(); ++i) res[i] = (cap.p[i] - c0).norm() - r0;
  const double med = UpperMedian(res);
  for (size_t i = 0; i < res.size(); ++i) dev[i] = std::abs(res[i] - med);
  const double sigma = std::max(1.4826 * UpperMedian(dev), 0.02);
  size_t kept = 0;
  for (size_t i = 0; i < res.size(); ++i) kept += use[i] = std::abs(res[i] - med) <= o.trim_sigmas * sigma;
  if (kept < o.min_points) std::fill(use.begin(), use.end(), 1), kept = cap.p.size();
  // Starting axes: two across the ray, one along it; start slightly prolate.
  const V3 u = cap.ray.unitOrthogonal(), v = cap.ray.cross(u);
  const std::vector<V3> axes = {u, v, (u + v).normalized(), (u - v).normalized(), cap.ray};
  double best = INFINITY;
  Spheroid out;
  for (const V3& ax : axes) {
    Spheroid s;
    s.x.head<3>() = c0;
    s.x(3) = std::acos(std::clamp(ax.z(), -1.0, 1.0));
    s.x(4) = std::atan2(ax.y(), ax.x());
    s.x(5) = std::log(r0 * 0.97);
    s.x(6) = 0.08;
    double cost = 0;
    s = RefineSpheroid(cap, use, s, o, &cost);
    if (cost < best) best = cost, out = s;
  }
  DiameterEstimate e;
  e.points = cap.p.size();
  e.kept = kept;
  e.diameter_mm = 2 * out.a();
  e.centre_m = out.centre() * 1e-3;
  double ss = 0;
  for (size_t i = 0; i < cap.p.size(); ++i)
    if (use[i]) ss += std::pow(out.residual(cap.p[i]), 2);
  e.rms_mm = std::sqrt(ss / std::max<size_t>(kept, 1));
  e.ok = std::isfinite(e.diameter_mm) && e.diameter_mm >= o.min_diameter_mm && e.diameter_mm <= o.max_diameter_mm &&
         std::abs(out.x(6)) < 0.5;
  if (!e.ok) return sphere;  // a runaway spheroid: keep the sphere
  return e;
}

DiameterEstimate FitSilhouette(const Cap& cap, const DiameterOptions& o) {
  DiameterEstimate e;
  e.points = e.kept = cap.p.size();
  // Basis across the ray.
  const V3 u = cap.ray.unitOrthogonal(), v = cap.ray.cross(u);
  Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
  std::vector<Eigen::Vector2d> q;
  for (const auto& p : cap.p) {
    const V3 d = p - cap.centroid;
    q.emplace_back(d.dot(u), d.dot(v));
    C += q.back() * q.back().transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
  const Eigen::Vector2d minor = es.eigenvectors().col(0);  // smallest eigenvalue first
  std::vector<double> t;
  for (const auto& p : q) t.push_back(p.dot(minor));
  e.diameter_mm = (InterpolatedQuantile(t, 0.98) - InterpolatedQuantile(t, 0.02)) / 0.96;
  e.centre_m = cap.centroid * 1e-3;
  e.ok = e.diameter_mm >= o.min_diameter_mm && e.diameter_mm <= o.max_diameter_mm;
  if (!e.ok) e.why = "silhouette extent out of range";
  return e;
}

}  // namespace

Result<DiameterFit> ParseDiameterFit(const std::string& name) {
  if (name == "sphere") return DiameterFit::kSphere;
  if (name == "spheroid") return DiameterFit::kSpheroid;
  if (name == "silhouette") return DiameterFit::kSilhouette;
  return Fail("unknown diameter fit '" + name + "' (sphere|spheroid|silhouette)");
}

const char* ToString(DiameterFit f) {
  return f == DiameterFit::kSphere ? "sphere" : f == DiameterFit::kSpheroid ? "spheroid" : "silhouette";
}

DiameterEstimate FitDiameter(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3f& eye,
                             const DiameterOptions& o) {
  if (points.size() < o.min_points) {
    DiameterEstimate e;
    e.points = points.size();
    e.why = "too few points (" + std::to_string(points.size()) + ")";
    return e;
  }
  const Cap cap = MakeCap(points, eye);
  switch (o.fit) {
    case DiameterFit::kSphere: return FitSphere(cap, o);
    case DiameterFit::kSpheroid: return FitSpheroid(cap, o);
    case DiameterFit::kSilhouette: break;
  }
  return FitSilhouette(cap, o);
}

}  // namespace pomona
