#pragma once
/// @file scenario.hpp
/// One pass through the magnetic-heading system of Groves Example 6.1, on any inputs: attitude -> C_n^b (2.22),
/// Earth field (6.1), magnetometer measurement (6.9), tilt-compensated heading from erroneous roll/pitch (6.6),
/// true heading with the database declination (6.7), and the heading error.
///
/// Units: angles in radians, fields in microtesla (any consistent unit works in the library; the JSON schema and
/// the CLI use uT).
#include <optional>
#include <string>

#include "maghead/attitude.hpp"
#include "maghead/types.hpp"

namespace maghead {

/// Where the Earth field of a scenario comes from when it is taken from a geomagnetic model.
struct ModelFieldQuery {
  std::string model = "wmm2025";  ///< built-in model name or a coefficient file path
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double height_km = 0.0;  ///< above the WGS84 ellipsoid
  std::string date;        ///< decimal year or YYYY-MM-DD, as given
  bool extrapolate = false;
};

/// Inputs of the system. Defaults are the error-free case; `Scenario::example_6_1()` gives the seed's inputs.
struct Scenario {
  Euler attitude;                              ///< true roll, pitch, yaw
  double roll_error_rad = 0.0;                 ///< delta phi: measured roll = true + error
  double pitch_error_rad = 0.0;                ///< delta theta
  double field_magnitude_uT = 0.0;             ///< B_E
  double declination_rad = 0.0;                ///< true alpha_nE, positive east
  double dip_rad = 0.0;                        ///< true gamma_nE, positive down
  std::optional<ModelFieldQuery> field_model;  ///< set when earth_field came from a model (informative)
  double declination_error_rad = 0.0;          ///< database declination = true + error
  Vec3 anomaly_n_uT = Vec3::Zero();            ///< m_A^n, NED
  Vec3 hard_iron_b_uT = Vec3::Zero();          ///< b_m, body axes
  Mat3 soft_iron_M = Mat3::Zero();             ///< M_m (not I + M_m)

  /// The inputs of Groves Example 6.1.
  static Scenario example_6_1();
};

/// Every intermediate quantity of the chain, in the order of the worked example.
struct ScenarioResult {
  Mat3 C_b_n;             ///< Groves C_n^b, eq. (2.22)
  Vec3 earth_field_n;     ///< m_E^n, eq. (6.1)
  Vec3 total_field_n;     ///< m_E^n + m_A^n
  Vec3 total_field_b;     ///< C_n^b (m_E^n + m_A^n)
  Mat3 soft_iron_factor;  ///< I_3 + M_m
  Vec3 magnetometer_b;    ///< m_m^b, eq. (6.9)
  double roll_measured_rad;
  double pitch_measured_rad;
  double heading_y;              ///< first atan2 argument of (6.6)
  double heading_x;              ///< second atan2 argument
  double horizontal;             ///< sqrt(x^2 + y^2)
  double magnetic_heading_rad;   ///< [0, 2 pi)
  double declination_used_rad;   ///< database declination
  double true_heading_rad;       ///< [0, 2 pi)
  double heading_error_rad;      ///< true_heading - yaw, (-pi, pi]
  bool heading_defined;          ///< false when the heading is undefined; undefined_reason says why:
  const char* undefined_reason;  ///< "horizontal field is zero" (below kUndefinedHeadingRelTol of |m_m^b|) or
                                 ///< "pitch is +/-90 deg" (within kGimbalLockTol_rad); nullptr when defined
};

/// Runs the chain. Never throws; check heading_defined.
ScenarioResult run_scenario(const Scenario& s) noexcept;

/// The JSON side (scenario_from_json, load_scenario_file, scenario_result_json) is maghead/scenario_io.hpp.

}  // namespace maghead
