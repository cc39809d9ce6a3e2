#pragma once
/// @file attitude.hpp
/// Euler angles and the nav-to-body direction cosine matrix, Groves eq. (2.22).
#include "maghead/types.hpp"

namespace maghead {

/// Roll phi, pitch theta, yaw psi of the body frame b relative to the NED frame n (radians).
struct Euler {
  double roll_rad = 0.0;
  double pitch_rad = 0.0;
  double yaw_rad = 0.0;
};

/// C_b_n (Groves C_n^b) from Euler angles, eq. (2.22): v_b = C_b_n * v_n. Any finite angles are accepted.
Mat3 dcm_body_from_nav(const Euler& e) noexcept;

/// Result of euler_from_dcm.
struct EulerFromDcm {
  Euler euler;       ///< roll (-pi, pi], pitch [-pi/2, pi/2], yaw [0, 2 pi)
  bool gimbal_lock;  ///< true when |pitch| is within kGimbalLockTol_rad of pi/2: roll and yaw are not separable;
                     ///< roll is then set to 0 and yaw carries yaw - roll (pitch +90 deg) or yaw + roll (-90 deg)
};

/// Pitch within this angle of +/-90 deg counts as gimbal lock (about 0.0002 deg).
inline constexpr double kGimbalLockTol_rad = 4e-6;

/// Euler angles from C_b_n (Groves C_n^b), the inverse of dcm_body_from_nav. The input should be a rotation matrix;
/// |C(0,2)| slightly above 1 from rounding is clamped, so the result never contains NaN for a finite input.
EulerFromDcm euler_from_dcm(const Mat3& C_b_n) noexcept;

}  // namespace maghead
