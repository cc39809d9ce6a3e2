#include "algebraic_fit.hpp"
#include "scatter.hpp"

#include <cmath>

namespace maghead::calib {

Normalisation normalisation(std::span<const Vec3> m) {
  Normalisation n;
  if (m.empty()) return n;
  Vec3 sum = Vec3::Zero();
  for (const Vec3& x : m) sum += x;
  n.centre = sum / static_cast<double>(m.size());
  double s2 = 0.0;
  for (const Vec3& x : m) s2 += (x - n.centre).squaredNorm();
  const double rms = std::sqrt(s2 / static_cast<double>(m.size()));
  n.scale = rms > 0.0 ? rms : 1.0;
  return n;
}

SphereFit fit_sphere_linear(std::span<const Vec3> m, const Normalisation& nrm) {
  // Unknowns (c_x, c_y, c_z, k), k = r^2 - |c|^2; row [2x, 2y, 2z, 1], right-hand side |x|^2.
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
  const double inv = 1.0 / nrm.scale;
  for (const Vec3& p : m) {
    const Vec3 x = (p - nrm.centre) * inv;
    const Eigen::Vector4d row(2.0 * x.x(), 2.0 * x.y(), 2.0 * x.z(), 1.0);
    add_outer_lower(A, row);
    rhs += row * x.squaredNorm();
  }
  A = A.selfadjointView<Eigen::Lower>();
  const Eigen::LDLT<Eigen::Matrix4d> ldlt(A);
  SphereFit f;
  if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-14)) return f;
  const Eigen::Vector4d sol = ldlt.solve(rhs);
  const Vec3 c = sol.head<3>();
  const double r2 = sol(3) + c.squaredNorm();
  if (!(r2 > 0.0) || !std::isfinite(r2)) return f;
  f.ok = true;
  f.centre = nrm.centre + nrm.scale * c;
  f.radius = nrm.scale * std::sqrt(r2);
  return f;
}

Eigen::Matrix<double, 10, 1> ellipsoid_design_row(const Vec3& x) {
  Eigen::Matrix<double, 10, 1> d;
  d << x.x() * x.x(), x.y() * x.y(), x.z() * x.z(), 2.0 * x.y() * x.z(), 2.0 * x.x() * x.z(), 2.0 * x.x() * x.y(),
      2.0 * x.x(), 2.0 * x.y(), 2.0 * x.z(), 1.0;
  return d;
}

Scatter10 ellipsoid_scatter(std::span<const Vec3> m, const Normalisation& nrm) {
  Scatter10 S = Scatter10::Zero();
  const double inv = 1.0 / nrm.scale;
  for (const Vec3& p : m) add_outer_lower(S, ellipsoid_design_row((p - nrm.centre) * inv));
  return S.selfadjointView<Eigen::Lower>();
}

bool unconstrained_quadric_is_ellipsoid(const Scatter10& S) {
  const Eigen::SelfAdjointEigenSolver<Scatter10> es(S);
  if (es.info() != Eigen::Success) return false;
  const Eigen::Matrix<double, 10, 1> v = es.eigenvectors().col(0);
  Mat3 A;
  A << v(0), v(5), v(4), v(5), v(1), v(3), v(4), v(3), v(2);
  const Vec3 ev = Eigen::SelfAdjointEigenSolver<Mat3>(A, Eigen::EigenvaluesOnly).eigenvalues();
  return ev(0) * ev(2) > 0.0 && ev(0) * ev(1) > 0.0;
}

EllipsoidFit fit_ellipsoid_li_griffiths(const Scatter10& S, const Normalisation& nrm) {
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Mat4 = Eigen::Matrix4d;
  EllipsoidFit f;
  const Mat6 S11 = S.topLeftCorner<6, 6>();
  const Eigen::Matrix<double, 6, 4> S12 = S.topRightCorner<6, 4>();
  const Mat4 S22 = S.bottomRightCorner<4, 4>();
  const Eigen::LDLT<Mat4> s22(S22);
  if (s22.info() != Eigen::Success || !(s22.rcond() > 1e-14)) return f;
  const Eigen::Matrix<double, 4, 6> S22_inv_S21 = s22.solve(S12.transpose());
  const Mat6 R = S11 - S12 * S22_inv_S21;
  // Constraint matrix C1 for k = 4 (Li & Griffiths eq. 8): kJ - I^2 = 1.
  Mat6 C1 = Mat6::Zero();
  C1.topLeftCorner<3, 3>() << -1, 1, 1, 1, -1, 1, 1, 1, -1;
  C1.bottomRightCorner<3, 3>() = -4.0 * Mat3::Identity();
  const Eigen::EigenSolver<Mat6> es(C1.inverse() * R);
  if (es.info() != Eigen::Success) return f;
  int best = -1;
  for (int i = 0; i < 6; ++i) {
    const auto ev = es.eigenvalues()(i);
    if (ev.real() > 0.0 && std::abs(ev.imag()) <= 1e-9 * std::abs(ev.real()) &&
        (best < 0 || ev.real() > es.eigenvalues()(best).real()))
      best = i;
  }
  if (best < 0) return f;
  const Eigen::Matrix<double, 6, 1> v1 = es.eigenvectors().col(best).real();
  const Eigen::Vector4d v2 = -S22_inv_S21 * v1;
  Mat3 A;
  A << v1(0), v1(5), v1(4), v1(5), v1(1), v1(3), v1(4), v1(3), v1(2);
  const Vec3 u = v2.head<3>();
  const Eigen::LDLT<Mat3> a(A);
  if (a.info() != Eigen::Success || !(a.rcond() > 1e-14)) return f;
  const Vec3 c = -a.solve(u);
  const double k = c.dot(A * c) - v2(3);
  if (!(std::abs(k) > 0.0) || !std::isfinite(k)) return f;
  const Mat3 M = A / k;  // (x' - c)^T M (x' - c) = 1 in normalised units
  const Eigen::LLT<Mat3> llt(M);
  if (llt.info() != Eigen::Success) return f;
  f.ok = true;
  f.centre = nrm.centre + nrm.scale * c;
  f.M = M / (nrm.scale * nrm.scale);
  return f;
}

}  // namespace maghead::calib
