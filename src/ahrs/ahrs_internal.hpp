#pragma once
// Internal to src/ahrs: the small linear algebra of the filter (ahrs.cpp, ahrs_mag.cpp, ahrs_setup.cpp) and the
// output of a state, shared by the filter and the smoother.
#include <cmath>
#include <cstdint>
#include <numbers>

#include "maghead/ahrs.hpp"

namespace maghead::detail {

using Mat9 = Eigen::Matrix<double, 9, 9>;
using Vec9 = Eigen::Matrix<double, 9, 1>;

// The frequency of the back-and-forth linear accelerations the accelerometer model is made for (a hand-held or
// body-worn sensor, BROAD's motions), Hz: the low-pass passes |H(f)| of them (the variance's acc_lin_gain term).
inline constexpr double kMotionHz = 1.0;
// Correlation time of what a low-pass leaves of such an acceleration: an oscillation of period 1 / f is correlated
// over about 1 / (2 pi f), s (0.16 s).
inline constexpr double kMotionResidualCorrS = 1.0 / (2.0 * std::numbers::pi * kMotionHz);

// A gap (dt > max_dt_s) adds its unknown rotation, |w - b_g| dt + 0.01 rad/s dt, to the attitude's 1-sigma. Beyond
// half a radian the filter starts again from the sample after the gap (levelling and compass, as at the start):
// the error state is a small angle (sin 0.5 = 0.479, 4 % off; at 1 rad 16 %), so a propagated attitude that
// uncertain no longer has a meaningful covariance, and the start's 2 deg / 10 deg are better founded. Without the
// bound a day-long gap gave a heading sigma of 1e14 deg, and the smoother's combination of such covariances
// printed zeros and NaN.
inline constexpr double kGapRestartRad = 0.5;

// Quaternion of the rotation vector v (rad).
// Per-sample increments are small (|v| < 0.05 rad up to 14 rad/s at 285 Hz): there the series of cos(a/2) and
// sin(a/2)/a to a^4 is exact to a^6/46080 < 4e-13, and costs no library call.
inline Quat quat_exp(const Vec3& v) noexcept {
  const double a2 = v.squaredNorm();
  if (a2 < 0.0025) {
    constexpr double k48 = 1.0 / 48.0, k384 = 1.0 / 384.0, k3840 = 1.0 / 3840.0;  // multiplications, not divisions
    const double c = 1.0 - 0.125 * a2 + a2 * a2 * k384, s = 0.5 - a2 * k48 + a2 * a2 * k3840;
    return Quat(c, s * v.x(), s * v.y(), s * v.z());
  }
  const double a = std::sqrt(a2), s = std::sin(0.5 * a) / a;
  return Quat(std::cos(0.5 * a), s * v.x(), s * v.y(), s * v.z());
}

// q / |q| for a q within ~1e-6 of unit length (a product of unit quaternions, each exact to the 4e-13 of
// quat_exp): one Newton step of 1 / sqrt(n2) from 1, 1.5 - 0.5 n2, whose error is 3/8 (n2 - 1)^2 (< 1e-24 here),
// without the square root and the four divisions of Eigen's normalized(). The length then stays 1 to rounding.
inline Quat renormalized(const Quat& q) noexcept {
  Quat r;
  r.coeffs() = q.coeffs() * (1.5 - 0.5 * q.squaredNorm());
  return r;
}

// The attitude q turned on by the body rate w_b (rad/s) over tau (s): gyro_delay_s's extrapolation of the output,
// real time and smoothed.
inline Quat extrapolated(const Quat& q, const Vec3& w_b, double tau) noexcept {
  return renormalized(q * quat_exp(w_b * tau));
}

// The active size of the error state: 9, or 6 while the d_m rows and columns of P are exactly zero (d_m closed
// and never opened since the initialisation: AhrsState::iron_cov false). Every update then acts on the leading
// N x N block only; the other entries of P, k, h and dx would stay zero, so the results are the same numbers.

// P -= a b^T on the leading N x N block, column by column (Eigen's generic outer product is slower for this
// fixed size).
template <int N>
inline void sub_outer(Mat9& P, const Vec9& a, const Vec9& b) noexcept {
  for (int j = 0; j < N; ++j) P.col(j).head<N>() -= a.head<N>() * b(j);
}

// Scalar Kalman update with gain k (any gain: Joseph form), h = P H^T, s = H P H^T + R.
// P' = (I - k H) P (I - k H)^T + k R k^T = P - k h^T - h k^T + s k k^T.
// With v = h - (s / 2) k this is P - k v^T - v k^T: two rank-one updates.
template <int N>
inline void joseph_update(Mat9& P, const Vec9& k, const Vec9& h, double s) noexcept {
  const Eigen::Matrix<double, N, 1> v = h.head<N>() - (0.5 * s) * k.head<N>();
  for (int j = 0; j < N; ++j) P.col(j).head<N>() -= k.head<N>() * v(j) + v * k(j);
}

inline double lowpass_alpha(double dt, double tau) noexcept { return tau > 0.0 ? 1.0 - std::exp(-dt / tau) : 1.0; }

/// Output (Euler angles, headings, sigmas) of the attitude q_n_b with attitude-error covariance P_tt (NED, rad^2).
AhrsOutput ahrs_output(const Quat& q_n_b, const Mat3& P_tt, const Vec3& bias_b, double declination_rad,
                       std::uint32_t flags) noexcept;
/// The same with C = C_n_b of q_n_b already at hand.
AhrsOutput ahrs_output(const Quat& q_n_b, const Mat3& C, const Mat3& P_tt, const Vec3& bias_b, double declination_rad,
                       std::uint32_t flags) noexcept;

}  // namespace maghead::detail
