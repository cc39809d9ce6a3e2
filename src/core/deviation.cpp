// The compass deviation curve fit (deviation.hpp).
#include "maghead/deviation.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <string>

#include "maghead/error.hpp"

namespace maghead {

DeviationCurve fit_deviation_curve(std::span<const double> psi_rad, std::span<const double> delta_rad) {
  if (psi_rad.size() != delta_rad.size()) throw InputError("deviation fit: headings and deviations differ in count");
  const auto n = static_cast<Eigen::Index>(psi_rad.size());
  if (n < 5) throw InputError("deviation fit: needs at least 5 points, got " + std::to_string(n));
  Eigen::MatrixXd A(n, 5);
  Eigen::VectorXd b(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double psi = psi_rad[static_cast<std::size_t>(i)];
    A.row(i) << 1.0, std::sin(psi), std::cos(psi), std::sin(2.0 * psi), std::cos(2.0 * psi);
    b(i) = delta_rad[static_cast<std::size_t>(i)];
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  if (qr.rank() < 5) throw InputError("deviation fit: the headings do not span the circle (rank-deficient fit)");
  const Eigen::VectorXd c = qr.solve(b);
  DeviationCurve d{c(0), c(1), c(2), c(3), c(4), 0.0};
  d.rms_residual_rad = std::sqrt((A * c - b).squaredNorm() / static_cast<double>(n));
  return d;
}

double deviation_at(const DeviationCurve& d, double psi_rad) noexcept {
  return d.A_rad + d.B_rad * std::sin(psi_rad) + d.C_rad * std::cos(psi_rad) + d.D_rad * std::sin(2.0 * psi_rad) +
         d.E_rad * std::cos(2.0 * psi_rad);
}

}  // namespace maghead
