// Analytic first-order sensitivities of the heading and the linearised (covariance-propagation) 1-sigma.
//
// With m = m_m^b = b_m + W t_b, t_b = C_n^b (m_E^n + m_A^n), W = I + M_m, measured roll phi and pitch theta:
//   y = -m_y cos phi + m_z sin phi,  x = m_x cos theta + m_y sin phi sin theta + m_z cos phi sin theta   (6.6)
//   psi = atan2(y, x) + alpha_hat,   d psi = (x dy - y dx) / (x^2 + y^2) + d alpha_hat                   (6.7)
// so with g_m = d psi / d m (a row):
//   d psi / d b_m = g_m,  d psi / d m_A^n = g_m W C_n^b,  d psi / d M_ij = g_m[i] t_b[j].
#include <cmath>

#include "maghead/attitude.hpp"
#include "maghead/budget.hpp"
#include "maghead/conventions.hpp"
#include "maghead/field.hpp"
#include "maghead/heading.hpp"

namespace maghead {

namespace {

constexpr std::size_t kRoll = 0, kPitch = 1, kDeclination = 2, kAnomaly = 3, kHardIron = 6, kSoftIron = 9;

}  // namespace

const std::array<ErrorParameter, kErrorParameterCount>& error_parameters() noexcept {
  using S = ErrorSource;
  static const std::array<ErrorParameter, kErrorParameterCount> table = {{
      {"roll_error_deg_per_deg", S::roll_error, "deg"},
      {"pitch_error_deg_per_deg", S::pitch_error, "deg"},
      {"declination_error_deg_per_deg", S::declination_error, "deg"},
      {"anomaly_north_deg_per_uT", S::anomaly, "uT"},
      {"anomaly_east_deg_per_uT", S::anomaly, "uT"},
      {"anomaly_down_deg_per_uT", S::anomaly, "uT"},
      {"hard_iron_x_deg_per_uT", S::hard_iron, "uT"},
      {"hard_iron_y_deg_per_uT", S::hard_iron, "uT"},
      {"hard_iron_z_deg_per_uT", S::hard_iron, "uT"},
      {"soft_iron_xx_deg_per_unit", S::soft_iron, "1"},
      {"soft_iron_xy_deg_per_unit", S::soft_iron, "1"},
      {"soft_iron_xz_deg_per_unit", S::soft_iron, "1"},
      {"soft_iron_yx_deg_per_unit", S::soft_iron, "1"},
      {"soft_iron_yy_deg_per_unit", S::soft_iron, "1"},
      {"soft_iron_yz_deg_per_unit", S::soft_iron, "1"},
      {"soft_iron_zx_deg_per_unit", S::soft_iron, "1"},
      {"soft_iron_zy_deg_per_unit", S::soft_iron, "1"},
      {"soft_iron_zz_deg_per_unit", S::soft_iron, "1"},
  }};
  return table;
}

Sensitivities heading_sensitivities(const Scenario& s) noexcept {
  Sensitivities out;
  const Mat3 C_b_n = dcm_body_from_nav(s.attitude);
  const Vec3 t_b = C_b_n * (field_ned(s.field_magnitude_uT, s.declination_rad, s.dip_rad) + s.anomaly_n_uT);
  const Mat3 W = Mat3::Identity() + s.soft_iron_M;
  const Vec3 m = s.hard_iron_b_uT + W * t_b;
  const double phi = s.attitude.roll_rad + s.roll_error_rad;
  const double theta = s.attitude.pitch_rad + s.pitch_error_rad;
  const double sphi = std::sin(phi), cphi = std::cos(phi), sth = std::sin(theta), cth = std::cos(theta);
  const MagneticHeading h = magnetic_heading(m, phi, theta);
  const double h2 = h.horizontal * h.horizontal;
  out.defined = h.horizontal > kUndefinedHeadingRelTol * m.norm();
  if (!out.defined) return out;
  const double g_y = h.x / h2, g_x = -h.y / h2;  // d atan2(y, x) / dy, / dx

  auto& J = out.rad_per_unit;
  J[kRoll] = g_y * (m.y() * sphi + m.z() * cphi) + g_x * (m.y() * cphi * sth - m.z() * sphi * sth);
  J[kPitch] = g_x * (-m.x() * sth + m.y() * sphi * cth + m.z() * cphi * cth);
  J[kDeclination] = 1.0;
  const Vec3 g_m = g_y * Vec3(0.0, -cphi, sphi) + g_x * Vec3(cth, sphi * sth, cphi * sth);
  out.rad_per_uT_measurement = g_m;
  const Vec3 g_anomaly = (W * C_b_n).transpose() * g_m;
  for (int k = 0; k < 3; ++k) {
    J[kAnomaly + k] = g_anomaly(k);
    J[kHardIron + k] = g_m(k);
  }
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) J[kSoftIron + static_cast<std::size_t>(3 * i + k)] = g_m(i) * t_b(k);
  return out;
}

double sensitivity_deg_per_unit(const Sensitivities& s, std::size_t i) noexcept {
  // rad/rad is deg/deg; rad per uT or per unit becomes deg per uT or per unit.
  return i <= kDeclination ? s.rad_per_unit[i] : rad_to_deg(s.rad_per_unit[i]);
}

double sigma_of(const BudgetSigma& sigma, ErrorSource source) noexcept {
  const double by_source[kErrorSourceCount] = {sigma.roll_rad,   sigma.pitch_rad,    sigma.declination_rad,
                                               sigma.anomaly_uT, sigma.hard_iron_uT, sigma.soft_iron,
                                               sigma.noise_uT};
  return by_source[static_cast<std::size_t>(source)];
}

namespace {

// Variance of the heading from `source` alone: sum of (dpsi/dp_i sigma)^2 over its parameters, i.e. the diagonal
// J Sigma J^T. Noise enters as a measurement error with the gradient d psi / d m_m^b.
double source_variance(const Sensitivities& J, const BudgetSigma& sigma, ErrorSource source) {
  const double sd = sigma_of(sigma, source);
  if (source == ErrorSource::noise) return sd * sd * J.rad_per_uT_measurement.squaredNorm();
  double sum = 0.0;
  for (std::size_t i = 0; i < kErrorParameterCount; ++i)
    if (error_parameters()[i].source == source) sum += J.rad_per_unit[i] * J.rad_per_unit[i];
  return sd * sd * sum;
}

}  // namespace

LinearisedStd linearised_std(const Scenario& s, const BudgetSigma& sigma) {
  LinearisedStd out;
  const Sensitivities at_nominal = heading_sensitivities(s);
  double total_var = 0.0;
  for (std::size_t k = 0; k < kErrorSourceCount; ++k) {
    const ErrorSource src = error_source(k);
    total_var += source_variance(at_nominal, sigma, src);
    out.per_source_rad[k] = std::sqrt(source_variance(heading_sensitivities(with_only_source(s, src)), sigma, src));
  }
  out.total_rad = std::sqrt(total_var);
  return out;
}

}  // namespace maghead
