#include "maghead/attitude.hpp"

#include <algorithm>
#include <cmath>

#include "maghead/conventions.hpp"

namespace maghead {

Mat3 dcm_body_from_nav(const Euler& e) noexcept {
  const double sphi = std::sin(e.roll_rad), cphi = std::cos(e.roll_rad);
  const double sth = std::sin(e.pitch_rad), cth = std::cos(e.pitch_rad);
  const double spsi = std::sin(e.yaw_rad), cpsi = std::cos(e.yaw_rad);
  Mat3 C;
  C << cth * cpsi, cth * spsi, -sth,                                                  //
      -cphi * spsi + sphi * sth * cpsi, cphi * cpsi + sphi * sth * spsi, sphi * cth,  //
      sphi * spsi + cphi * sth * cpsi, -sphi * cpsi + cphi * sth * spsi, cphi * cth;
  return C;
}

EulerFromDcm euler_from_dcm(const Mat3& C) noexcept {
  EulerFromDcm out{};
  const double s = std::clamp(-C(0, 2), -1.0, 1.0);
  const double pitch = std::asin(s);
  out.euler.pitch_rad = pitch;
  if (std::abs(std::abs(pitch) - kPi / 2.0) < kGimbalLockTol_rad) {
    // cos(theta) ~ 0: rows 1 and 2 of the first two columns hold functions of (psi - phi) or (psi + phi) only.
    out.gimbal_lock = true;
    out.euler.roll_rad = 0.0;
    // With phi = 0: C(1,0) = -sin psi, C(1,1) = cos psi.
    out.euler.yaw_rad = wrap_heading_rad(std::atan2(-C(1, 0), C(1, 1)));
    out.euler.pitch_rad = std::copysign(kPi / 2.0, pitch);
    return out;
  }
  out.gimbal_lock = false;
  double roll = std::atan2(C(1, 2), C(2, 2));
  if (roll == -kPi) roll = kPi;
  out.euler.roll_rad = roll;
  out.euler.yaw_rad = wrap_heading_rad(std::atan2(C(0, 1), C(0, 0)));
  return out;
}

}  // namespace maghead
