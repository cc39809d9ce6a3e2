#include "maghead/field.hpp"

#include <cmath>

namespace maghead {

Vec3 field_ned(double magnitude, double declination_rad, double dip_rad) noexcept {
  const double cg = std::cos(dip_rad);
  return Vec3(std::cos(declination_rad) * cg, std::sin(declination_rad) * cg, std::sin(dip_rad)) * magnitude;
}

FieldElements field_elements(const Vec3& m_n) noexcept {
  FieldElements e;
  e.H = std::hypot(m_n.x(), m_n.y());
  e.F = std::hypot(e.H, m_n.z());
  e.declination_rad = (e.H > 0.0) ? std::atan2(m_n.y(), m_n.x()) : 0.0;
  e.dip_rad = (e.F > 0.0) ? std::atan2(m_n.z(), e.H) : 0.0;
  return e;
}

}  // namespace maghead
