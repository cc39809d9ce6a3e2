#include "maghead/heading.hpp"

#include <cmath>

#include "maghead/conventions.hpp"

namespace maghead {

RollPitch level_from_specific_force(const Vec3& f_b) noexcept {
  RollPitch rp;
  if (f_b.y() == 0.0 && f_b.z() == 0.0) {
    rp.roll_rad = 0.0;
  } else {
    rp.roll_rad = std::atan2(-f_b.y(), -f_b.z());
    if (rp.roll_rad == -kPi) rp.roll_rad = kPi;
  }
  rp.pitch_rad = std::atan2(f_b.x(), std::hypot(f_b.y(), f_b.z()));
  return rp;
}

MagneticHeading magnetic_heading(const Vec3& m_b, double roll_rad, double pitch_rad) noexcept {
  const double sphi = std::sin(roll_rad), cphi = std::cos(roll_rad);
  const double sth = std::sin(pitch_rad), cth = std::cos(pitch_rad);
  MagneticHeading h;
  h.y = -m_b.y() * cphi + m_b.z() * sphi;
  h.x = m_b.x() * cth + m_b.y() * sphi * sth + m_b.z() * cphi * sth;
  h.horizontal = std::hypot(h.x, h.y);
  h.heading_rad = wrap_heading_rad(std::atan2(h.y, h.x));
  return h;
}

double true_heading_rad(double magnetic_heading_rad, double declination_rad) noexcept {
  return wrap_heading_rad(magnetic_heading_rad + declination_rad);
}

double heading_error_rad(double heading_estimate_rad, double heading_true_rad) noexcept {
  return wrap_difference_rad(heading_estimate_rad - heading_true_rad);
}

}  // namespace maghead
