// The host-side geometry of the matcher's inputs: each fruitlet's PCA frame, the shape
// encoder's normalisation and the positional descriptor's box corners (tools/train/model.py).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "pipeline/matcher/pca_geometry.h"

namespace pomona {
namespace {

// The PCA frame of tools/train/model.py::pca_frame (float64, sign convention included).
void PcaFrame(const Cloud& c, Eigen::Vector3d& mu, Eigen::Matrix3d& E) {
  const size_t n = c.size();
  mu.setZero();
  for (const auto& p : c) mu += Eigen::Vector3d(p[0], p[1], p[2]);
  mu /= double(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : c) {
    const Eigen::Vector3d x = Eigen::Vector3d(p[0], p[1], p[2]) - mu;
    cov += x * x.transpose();
  }
  cov /= double(n);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);  // ascending, as numpy eigh
  Eigen::Vector3d e1 = es.eigenvectors().col(2), e2 = es.eigenvectors().col(1);
  for (Eigen::Vector3d* e : {&e1, &e2}) {
    int arg = 0;
    for (int k = 1; k < 3; ++k)
      if (std::fabs((*e)[k]) > std::fabs((*e)[arg])) arg = k;
    if ((*e)[arg] < 0) *e = -*e;
  }
  E.col(0) = e1;
  E.col(1) = e2;
  E.col(2) = e1.cross(e2);
}

}  // namespace

std::vector<std::array<double, 3>> ShapeNormalize(const Cloud& c) {
  Eigen::Vector3d mu;
  Eigen::Matrix3d E;
  PcaFrame(c, mu, E);
  double r = 0;
  std::vector<std::array<double, 3>> out(c.size());
  for (size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3d x = Eigen::Vector3d(c[i][0], c[i][1], c[i][2]) - mu;
    r = std::max(r, std::fabs(x.dot(E.col(0))));
    out[i] = {x[0], x[1], x[2]};
  }
  if (!(r > 0)) r = 1;
  for (auto& p : out)
    for (auto& v : p) v /= r;
  return out;
}

std::vector<double> PositionCorners(const Cloud& c, bool box) {
  Eigen::Vector3d mu;
  Eigen::Matrix3d E;
  PcaFrame(c, mu, E);
  std::vector<double> q1, q2, q3;
  for (const auto& p : c) {
    const Eigen::Vector3d q = E.transpose() * (Eigen::Vector3d(p[0], p[1], p[2]) - mu);
    q1.push_back(q[0]);
    q2.push_back(q[1]);
    q3.push_back(q[2]);
  }
  const auto [x0, x1] = std::minmax_element(q1.begin(), q1.end());
  const auto [y0, y1] = std::minmax_element(q2.begin(), q2.end());
  std::sort(q3.begin(), q3.end());
  const size_t n = q3.size();
  const double zm = n % 2 ? q3[n / 2] : 0.5 * (q3[n / 2 - 1] + q3[n / 2]);
  std::vector<double> zs = {zm};
  if (box) zs = {q3.front(), q3.back()};
  std::vector<double> out;
  for (double x : {*x0, *x1})
    for (double y : {*y0, *y1})
      for (double z : zs) {
        const Eigen::Vector3d p = mu + E * Eigen::Vector3d(x, y, z);
        out.insert(out.end(), {p[0], p[1], p[2]});
      }
  return out;
}

}  // namespace pomona
