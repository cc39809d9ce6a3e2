#pragma once
/// @file sensor_model.hpp
/// The magnetometer measurement model, Groves eq. (6.9), and its inverse (applying a calibration):
///
///     m_m^b = b_m + (I_3 + M_m) C_n^b (m_E^n + m_A^n) [+ w_m]
///     m^b   = W^-1 (m_m^b - b_m),   W = I_3 + M_m
///
/// | symbol  | meaning                                   | code           | JSON key (calibration file) |
/// |---------|-------------------------------------------|----------------|-----------------------------|
/// | b_m     | hard-iron offset, sensor axes (*)         | `hard_iron_s`  | `hard_iron`                 |
/// | M_m     | soft-iron (and scale/misalignment) matrix | `soft_iron_M`  | (scenario: `soft_iron_body`)|
/// | W       | I_3 + M_m                                 | `W`            | `soft_iron`                 |
/// | W^-1    | correction matrix                         | `correction()` | `correction`                |
/// | m_A^n   | local anomaly, NED                        | `m_A_n`        | `anomaly_ned_uT`            |
/// | w_m     | white measurement noise, each body axis   | `noise_sigma`  | `noise_uT`                  |
///
/// Fusion/Magneto convention m_c = S (m - h):  S = W^-1, h = b_m.
/// (*) Groves writes the model in body axes, taking the sensor axes as the body's; a calibration holds its offset
/// in the axes of the raw data (MagCalibration::hard_iron_s; the heading pipeline maps them to the body after
/// calibrating). The simulation functions below work in body axes, as eq. (6.9).
#include <random>

#include "maghead/types.hpp"

namespace maghead {

/// Hard and soft iron of a magnetometer, in the form of eq. (6.9). W must be invertible to apply it.
struct MagCalibration {
  Vec3 hard_iron_s = Vec3::Zero();  ///< b_m, sensor axes, unit of the measurements (named hard_iron_b up to 0.1.0)
  Mat3 W = Mat3::Identity();        ///< I_3 + M_m (dimensionless)

  /// M_m = W - I_3.
  Mat3 soft_iron_M() const { return W - Mat3::Identity(); }
  /// W^-1.
  Mat3 correction() const { return W.inverse(); }
};

/// Noise-free measurement, eq. (6.9): b_m + (I + M_m) C_b_n (m_E_n + m_A_n).
Vec3 magnetometer_measurement(const Mat3& C_b_n, const Vec3& m_E_n, const Vec3& m_A_n, const Vec3& hard_iron_b,
                              const Mat3& soft_iron_M) noexcept;

/// Same, with independent zero-mean Gaussian noise of standard deviation noise_sigma on each body axis.
Vec3 magnetometer_measurement(const Mat3& C_b_n, const Vec3& m_E_n, const Vec3& m_A_n, const Vec3& hard_iron_b,
                              const Mat3& soft_iron_M, double noise_sigma, std::mt19937_64& rng);

/// Applies a calibration: W^-1 (m_m - b_m), in the axes of the measurements. Pass a precomputed W^-1 for many
/// samples.
Vec3 apply_calibration(const Mat3& correction, const Vec3& hard_iron_s, const Vec3& m_m_b) noexcept;
Vec3 apply_calibration(const MagCalibration& cal, const Vec3& m_m_b);

}  // namespace maghead
