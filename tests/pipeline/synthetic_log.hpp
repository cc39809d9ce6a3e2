#pragma once
// Synthetic sensor logs from known truth, for the pipeline tests: attitudes, Earth field, calibration, axis mapping
// and noise are chosen; the raw sensor values are computed with the forward model (Groves eq. 6.9 and
// f_b = C_b_n (0, 0, -g)) and the sensor-from-body rotation C_s_b = C_b_s^T.
#include <random>
#include <string>
#include <vector>

#include "maghead/attitude.hpp"
#include "maghead/axes.hpp"
#include "maghead/conventions.hpp"
#include "maghead/field.hpp"
#include "maghead/sensor_model.hpp"

namespace maghead::test {

struct SyntheticTruth {
  double field_uT = 50.0;
  double declination_rad = deg_to_rad(7.5);
  double dip_rad = deg_to_rad(62.0);
  double gravity = 9.80665;
  double mag_noise_uT = 0.0;        ///< sigma per sensor axis
  double acc_noise = 0.0;           ///< sigma per sensor axis, accelerometer unit
  double attitude_noise_rad = 0.0;  ///< sigma on the roll_deg/pitch_deg columns
  double max_tilt_rad = deg_to_rad(35.0);
  MagCalibration calibration;  ///< the sensor's hard/soft iron (sensor axes)
  SensorAxes axes;
};

struct SyntheticSample {
  Euler attitude;                                ///< truth (yaw = true heading)
  Vec3 m_s, f_s;                                 ///< raw sensor readings
  double roll_meas_rad = 0, pitch_meas_rad = 0;  ///< attitude "from elsewhere", with noise
};

/// A calibration with a visible hard iron and a mild soft iron (W well conditioned).
inline MagCalibration example_calibration() {
  MagCalibration c;
  c.hard_iron_s = Vec3(12.0, -7.5, 4.0);
  c.W << 1.04, 0.02, -0.01, 0.02, 0.97, 0.015, -0.01, 0.015, 1.01;
  return c;
}

inline std::vector<SyntheticSample> make_samples(const SyntheticTruth& t, std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> yaw(0.0, kTwoPi), tilt(-t.max_tilt_rad, t.max_tilt_rad);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const Vec3 m_n = field_ned(t.field_uT, t.declination_rad, t.dip_rad);
  const Mat3 C_s_b = t.axes.C_b_s.transpose();
  std::vector<SyntheticSample> out(n);
  for (auto& s : out) {
    s.attitude = {tilt(rng), tilt(rng), yaw(rng)};
    const Mat3 C_b_n = dcm_body_from_nav(s.attitude);
    const Vec3 m_true_s = C_s_b * (C_b_n * m_n);
    const Vec3 noise_m(gauss(rng), gauss(rng), gauss(rng));
    s.m_s = t.calibration.hard_iron_s + t.calibration.W * m_true_s + t.mag_noise_uT * noise_m;
    const Vec3 noise_a(gauss(rng), gauss(rng), gauss(rng));
    s.f_s = C_s_b * (C_b_n * Vec3(0.0, 0.0, -t.gravity)) + t.acc_noise * noise_a;
    s.roll_meas_rad = s.attitude.roll_rad + t.attitude_noise_rad * gauss(rng);
    s.pitch_meas_rad = s.attitude.pitch_rad + t.attitude_noise_rad * gauss(rng);
  }
  return out;
}

}  // namespace maghead::test
