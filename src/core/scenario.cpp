#include "maghead/scenario.hpp"

#include <cmath>

#include "maghead/conventions.hpp"
#include "maghead/field.hpp"
#include "maghead/heading.hpp"
#include "maghead/sensor_model.hpp"

namespace maghead {

Scenario Scenario::example_6_1() {
  Scenario s;
  s.attitude = {deg_to_rad(4.0), deg_to_rad(-6.0), deg_to_rad(30.0)};
  s.roll_error_rad = deg_to_rad(0.1);
  s.pitch_error_rad = deg_to_rad(-0.15);
  s.field_magnitude_uT = 45.0;
  s.declination_rad = deg_to_rad(10.0);
  s.dip_rad = deg_to_rad(40.0);
  s.declination_error_rad = deg_to_rad(0.3);
  s.anomaly_n_uT = Vec3(2.0, -1.8, 3.0);
  s.hard_iron_b_uT = Vec3(-1.0, -0.5, 1.0);
  s.soft_iron_M << 0.012, -0.014, 0.006,  //
      -0.008, 0.007, 0.017,               //
      0.003, -0.019, -0.011;
  return s;
}

ScenarioResult run_scenario(const Scenario& s) noexcept {
  ScenarioResult r{};
  r.C_b_n = dcm_body_from_nav(s.attitude);
  r.earth_field_n = field_ned(s.field_magnitude_uT, s.declination_rad, s.dip_rad);
  r.total_field_n = r.earth_field_n + s.anomaly_n_uT;
  r.total_field_b = r.C_b_n * r.total_field_n;
  r.soft_iron_factor = Mat3::Identity() + s.soft_iron_M;
  r.magnetometer_b = s.hard_iron_b_uT + r.soft_iron_factor * r.total_field_b;
  r.roll_measured_rad = s.attitude.roll_rad + s.roll_error_rad;
  r.pitch_measured_rad = s.attitude.pitch_rad + s.pitch_error_rad;
  const MagneticHeading h = magnetic_heading(r.magnetometer_b, r.roll_measured_rad, r.pitch_measured_rad);
  r.heading_y = h.y;
  r.heading_x = h.x;
  r.horizontal = h.horizontal;
  r.magnetic_heading_rad = h.heading_rad;
  r.declination_used_rad = s.declination_rad + s.declination_error_rad;
  r.true_heading_rad = true_heading_rad(h.heading_rad, r.declination_used_rad);
  r.heading_error_rad = heading_error_rad(r.true_heading_rad, s.attitude.yaw_rad);
  const double norm = r.magnetometer_b.norm();
  r.heading_defined = true;
  r.undefined_reason = nullptr;
  if (!(std::isfinite(norm) && std::isfinite(h.horizontal))) {
    // Not a zero field: the values (a hard iron or anomaly near 1e300, say) are too large to compute with.
    r.heading_defined = false;
    r.undefined_reason = "the magnetometer values are too large to compute with (the field norm overflows)";
  } else if (!(norm > 0.0 && h.horizontal > kUndefinedHeadingRelTol * norm)) {
    r.heading_defined = false;
    r.undefined_reason = "the horizontal field is zero: magnetic heading is undefined";
  } else if (std::abs(std::abs(wrap_difference_rad(r.pitch_measured_rad)) - kPi / 2.0) < kGimbalLockTol_rad) {
    r.heading_defined = false;
    r.undefined_reason = "pitch is +/-90 deg: heading is undefined (roll and yaw are not separable)";
  }
  return r;
}

}  // namespace maghead
