#pragma once
/// @file conventions.hpp
/// The conventions of maghead, written once. Every statement here is pinned by tests/core/conventions_test.cpp.
///
/// Frames
///  - n: local navigation frame, North-East-Down (NED).
///  - b: body frame, x forward, y right, z down (FRD).
///
/// Transformation matrices: destination on the left, source on the right, so adjacent frames cancel:
///    v_b = C_b_n * v_n,      C_a_c = C_a_b * C_b_c.
///  Mapping to Groves' notation (superscript = destination, subscript = source):
///    code `C_b_n`  ==  Groves C_n^b  (nav-to-body, eq. 2.22)
///    code `C_n_b`  ==  Groves C_b^n  (body-to-nav)  = C_b_n^T
///
/// Angles
///  - Radians inside the library, degrees only at the edges (CLI, JSON files); names carry the unit (`_rad`, `_deg`).
///  - Euler angles (roll phi, pitch theta, yaw psi) rotate n into b in the order yaw about z, pitch about the new y,
///    roll about the new x. Ranges returned: roll (-pi, pi], pitch [-pi/2, pi/2], yaw [0, 2 pi).
///  - Heading: [0, 2 pi) rad, [0, 360) deg, clockwise from north seen from above (towards east).
///  - Heading differences (errors): (-pi, pi] rad, (-180, 180] deg.
///  - Declination (alpha_nE): positive east, i.e. magnetic north lies east of true north;
///    true heading = magnetic heading + declination (Groves eq. 6.7).
///  - Dip / inclination (gamma_nE): positive when the field points down (northern hemisphere).
///
/// Field vectors may be in any consistent unit (uT, nT, counts); functions never assume one unless the name says so.

#include <numbers>

namespace maghead {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kTwoPi = 2.0 * std::numbers::pi;
inline constexpr double kDegPerRad = 180.0 / std::numbers::pi;
inline constexpr double kRadPerDeg = std::numbers::pi / 180.0;

constexpr double deg_to_rad(double deg) noexcept { return deg * kRadPerDeg; }
constexpr double rad_to_deg(double rad) noexcept { return rad * kDegPerRad; }

/// Nanotesla (the geomagnetic models' unit) per microtesla (the scenario and calibration unit).
inline constexpr double kNanoteslaPerMicrotesla = 1000.0;
/// nT to uT: one correctly rounded division (the only conversion used by maghead).
constexpr double nT_to_uT(double nT) noexcept { return nT / kNanoteslaPerMicrotesla; }

/// Wraps an angle into the heading range [0, 2 pi). Returns +0 for -0 and for inputs that round to 2 pi.
double wrap_heading_rad(double angle_rad) noexcept;
/// Wraps an angle into the heading range [0, 360).
double wrap_heading_deg(double angle_deg) noexcept;
/// Wraps an angle difference into (-pi, pi].
double wrap_difference_rad(double angle_rad) noexcept;
/// Wraps an angle difference into (-180, 180].
double wrap_difference_deg(double angle_deg) noexcept;

}  // namespace maghead
