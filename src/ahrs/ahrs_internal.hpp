#pragma once
// Internal to src/ahrs: the small linear algebra of the filter (ahrs.cpp, ahrs_mag.cpp, ahrs_setup.cpp) and the
// output of a state, shared by the filter and the smoother.
#include <cmath>
#include <cstdint>

#include "maghead/ahrs.hpp"

namespace maghead::detail {

using Mat9 = Eigen::Matrix<double, 9, 9>;
using Vec9 = Eigen::Matrix<double, 9, 1>;

// Quaternion of the rotation vector v (rad).
// Per-sample increments are small (|v| < 0.05 rad up to 14 rad/s at 285 Hz): there the series of cos(a/2) and
// sin(a/2)/a to a^4 is exact to a^6/46080 < 4e-13, and costs no library call.
inline Quat quat_exp(const Vec3& v) noexcept {
  const double a2 = v.squaredNorm();
  if (a2 < 0.0025) {
    const double c = 1.0 - a2 / 8.0 + a2 * a2 / 384.0, s = 0.5 - a2 / 48.0 + a2 * a2 / 3840.0;
    return Quat(c, s * v.x(), s * v.y(), s * v.z());
  }
  const double a = std::sqrt(a2), s = std::sin(0.5 * a) / a;
  return Quat(std::cos(0.5 * a), s * v.x(), s * v.y(), s * v.z());
}

// Scalar Kalman update with gain k (any gain: Joseph form), h = P H^T, s = H P H^T + R.
// P' = (I - k H) P (I - k H)^T + k R k^T = P - k h^T - h k^T + s k k^T.
// P -= a b^T, column by column (Eigen's generic outer product is slower for this fixed size).
inline void sub_outer(Mat9& P, const Vec9& a, const Vec9& b) noexcept {
  for (int j = 0; j < 9; ++j) P.col(j) -= a * b(j);
}

// With v = h - (s / 2) k this is P - k v^T - v k^T: two rank-one updates.
inline void joseph_update(Mat9& P, const Vec9& k, const Vec9& h, double s) noexcept {
  const Vec9 v = h - (0.5 * s) * k;
  for (int j = 0; j < 9; ++j) P.col(j) -= k * v(j) + v * k(j);
}

inline double lowpass_alpha(double dt, double tau) noexcept { return tau > 0.0 ? 1.0 - std::exp(-dt / tau) : 1.0; }

/// Output (Euler angles, headings, sigmas) of the attitude q_n_b with attitude-error covariance P_tt (NED, rad^2).
AhrsOutput ahrs_output(const Quat& q_n_b, const Mat3& P_tt, const Vec3& bias_b, double declination_rad,
                       std::uint32_t flags) noexcept;

}  // namespace maghead::detail
