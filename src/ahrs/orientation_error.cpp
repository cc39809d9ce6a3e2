// BROAD's orientation error metric and the ENU-sensor / NED-body frame conversion (orientation_error.hpp).
#include "maghead/orientation_error.hpp"

#include <algorithm>
#include <cmath>

namespace maghead {

OrientationError orientation_error(const Quat& q_est, const Quat& q_ref) noexcept {
  const Quat d = q_est.normalized() * q_ref.normalized().conjugate();
  const double w = std::abs(d.w()), z = std::abs(d.z());
  OrientationError e;
  e.total_rad = 2.0 * std::acos(std::min(1.0, w));
  e.heading_rad = 2.0 * std::atan2(z, w);
  e.inclination_rad = 2.0 * std::acos(std::min(1.0, std::sqrt(w * w + z * z)));
  e.heading_signed_rad = std::copysign(e.heading_rad, d.w() < 0.0 ? -d.z() : d.z());
  return e;
}

Quat quat_enu_from_ned() noexcept {
  Mat3 C_enu_ned;
  C_enu_ned << 0, 1, 0,  //
      1, 0, 0,           //
      0, 0, -1;
  return Quat(C_enu_ned);
}

Quat nav_from_body_from_enu_sensor(const Quat& q_enu_s, const Mat3& C_b_s) noexcept {
  const Quat q_s_b(Mat3(C_b_s.transpose()));
  return (quat_enu_from_ned().conjugate() * q_enu_s.normalized() * q_s_b).normalized();
}

Quat enu_sensor_from_nav_body(const Quat& q_n_b, const Mat3& C_b_s) noexcept {
  const Quat q_b_s(C_b_s);
  return (quat_enu_from_ned() * q_n_b.normalized() * q_b_s).normalized();
}

}  // namespace maghead
