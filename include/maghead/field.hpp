#pragma once
/// @file field.hpp
/// The Earth's magnetic field vector in the NED frame from magnitude, declination and dip, Groves eq. (6.1),
/// and the inverse. Any consistent unit of flux density.
#include "maghead/types.hpp"

namespace maghead {

/// The field elements of a NED field vector m_n = (X north, Y east, Z down).
struct FieldElements {
  double F = 0.0;                ///< total intensity |m_n| (unit of the vector)
  double H = 0.0;                ///< horizontal intensity sqrt(X^2 + Y^2)
  double declination_rad = 0.0;  ///< alpha_nE = atan2(Y, X), positive east, (-pi, pi]; 0 when H == 0
  double dip_rad = 0.0;          ///< gamma_nE = atan2(Z, H), positive down, [-pi/2, pi/2]; 0 when F == 0
};

/// m_E^n = B_E (cos alpha cos gamma, sin alpha cos gamma, sin gamma), eq. (6.1).
Vec3 field_ned(double magnitude, double declination_rad, double dip_rad) noexcept;

/// F, H, declination and dip of a NED vector (inverse of field_ned for magnitude >= 0, |dip| <= pi/2).
FieldElements field_elements(const Vec3& m_n) noexcept;

}  // namespace maghead
