#pragma once
/// @file heading.hpp
/// Levelling from specific force, tilt-compensated magnetic heading (Groves eq. 6.6) and true heading (eq. 6.7).
#include "maghead/types.hpp"

namespace maghead {

/// Roll and pitch of the body (radians).
struct RollPitch {
  double roll_rad = 0.0;   ///< (-pi, pi]
  double pitch_rad = 0.0;  ///< [-pi/2, pi/2]
};

/// Levelling for a body at rest: the accelerometer measures the specific force f_b = C_b_n (0, 0, -g), so
///   roll = atan2(-f_y, -f_z),  pitch = atan2(f_x, sqrt(f_y^2 + f_z^2))   (Groves eq. 5.101).
/// f_b in any unit (m/s^2 or g). A zero vector gives roll = pitch = 0; check the norm (see tilt flag) first.
RollPitch level_from_specific_force(const Vec3& f_b) noexcept;

/// Result of the tilt-compensated heading.
struct MagneticHeading {
  double heading_rad = 0.0;  ///< magnetic heading psi_mb in [0, 2 pi)
  double y = 0.0;            ///< first atan2 argument of eq. (6.6): -m_y cos(phi) + m_z sin(phi)
  double x = 0.0;            ///< second: m_x cos(theta) + m_y sin(phi) sin(theta) + m_z cos(phi) sin(theta)
  double horizontal = 0.0;   ///< sqrt(x^2 + y^2): the horizontal field seen by the sensor (unit of m_b).
                             ///< The heading is undefined where it is 0, and its noise grows as sigma_m / horizontal.
};

/// Tilt-compensated magnetic heading from a (corrected) body-frame field m_b and roll/pitch estimates, eq. (6.6).
MagneticHeading magnetic_heading(const Vec3& m_b, double roll_rad, double pitch_rad) noexcept;

/// True heading (eq. 6.7): psi_nb = psi_mb + alpha_nE, wrapped to [0, 2 pi).
double true_heading_rad(double magnetic_heading_rad, double declination_rad) noexcept;

/// Heading error, estimate minus truth, wrapped to (-pi, pi].
double heading_error_rad(double heading_estimate_rad, double heading_true_rad) noexcept;

/// Relative horizontal field below which a heading is reported as undefined (geometry error): the horizontal
/// component is less than 1e-9 of the total field, i.e. the field is vertical in the body's levelled frame to
/// within 1e-9 rad and float rounding decides the angle.
inline constexpr double kUndefinedHeadingRelTol = 1e-9;

}  // namespace maghead
