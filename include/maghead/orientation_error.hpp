#pragma once
/// @file orientation_error.hpp
/// The orientation error metric of the BROAD benchmark (Laidig et al., "BROAD - A Benchmark for Robust Inertial
/// Orientation Estimation", Data 6(7):72, 2021), and the frame conversion between BROAD's reference quaternions and
/// maghead's.
///
/// Both quaternions rotate the same body (or sensor) frame into the same earth frame whose third axis is vertical
/// (ENU or NED): v_e = q v_b q*. With q_diff = q_est * q_ref^-1 = (w, x, y, z):
///
///     total error        2 acos |w|                       [0, pi]
///     heading error      2 atan(|z| / |w|)                [0, pi]   (the rotation about the vertical)
///     inclination error  2 acos sqrt(w^2 + z^2)           [0, pi]   (the tilt of the vertical)
///
/// q_diff is expressed in the earth frame, so each figure is unchanged when both quaternions are re-expressed in
/// another earth frame with a vertical third axis (ENU <-> NED swaps x and y and flips z: |z| and w are kept), and
/// when both are re-expressed for another body frame (q -> q * q_b_s cancels in q_diff).
#include "maghead/types.hpp"

#include <Eigen/Geometry>

namespace maghead {

using Quat = Eigen::Quaterniond;  ///< Hamilton quaternion (Eigen stores x, y, z, w; constructor order w, x, y, z)

/// The three errors of one sample, radians.
struct OrientationError {
  double total_rad = 0.0;
  double heading_rad = 0.0;
  double inclination_rad = 0.0;
  /// The heading error with its sign, (-pi, pi]: 2 atan2(z, w) with w >= 0, positive when the estimate is turned
  /// from the reference about the earth frame's third axis (NED: down, the estimate's heading the larger).
  double heading_signed_rad = 0.0;
};

/// BROAD's errors of q_est against q_ref (both normalised here; any sign of either).
OrientationError orientation_error(const Quat& q_est, const Quat& q_ref) noexcept;

/// q_enu_ned: the rotation that takes NED vectors to ENU (x_E = y_N ... : (N, E, D) -> (E, N, -D)).
Quat quat_enu_from_ned() noexcept;

/// A BROAD-style reference q_enu_s (sensor frame s to ENU) as maghead's q_n_b (body FRD to NED) for the sensor
/// mounting C_b_s (axes.hpp):  q_n_b = q_ned_enu * q_enu_s * q_s_b.
Quat nav_from_body_from_enu_sensor(const Quat& q_enu_s, const Mat3& C_b_s) noexcept;

/// The inverse: maghead's q_n_b as q_enu_s (the form BROAD's evaluation expects).
Quat enu_sensor_from_nav_body(const Quat& q_n_b, const Mat3& C_b_s) noexcept;

}  // namespace maghead
