#pragma once
// Synthetic IMU recordings from a known attitude history, through the project's own measurement models:
// gyro = exact body rate between samples (log(q_{k-1}^-1 q_k) / dt, the inverse of the filter's strapdown step)
// + bias + white noise; accelerometer f_b = C_b_n (a_n - g_n) with g_n = (0, 0, g) + white noise;
// magnetometer eq. (6.9) (sensor_model.hpp) + white noise. Sensor axes = body axes.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "maghead/ahrs.hpp"
#include "maghead/conventions.hpp"
#include "maghead/sensor_model.hpp"

namespace maghead::test {

struct SimConfig {
  double rate_hz = 100.0;
  double duration_s = 60.0;
  Vec3 bias_b = Vec3::Zero();                                // gyro bias, rad/s
  double gyro_noise = 1e-4;                                  // rad/s/sqrt(Hz)
  double acc_noise = 0.03;                                   // m/s^2 per sample
  double mag_noise = 0.2;                                    // uT per sample, each axis
  double F_uT = 48.0, dip_rad = 1.1, declination_rad = 0.0;  // Earth field (dip 63 deg)
  std::function<Vec3(double)> lin_acc_n;                     // linear acceleration a_n(t), m/s^2 (none if empty)
  std::function<Vec3(double)> anomaly_n;                     // environmental m_A^n(t), uT
  std::function<Vec3(double)> iron_b;                        // body-fixed hard-iron change b_m(t), uT
  double mag_delay_s = 0.0;  // the magnetometer's latency: the reading at t is the field at t - mag_delay_s
  std::uint64_t seed = 1;
};

struct SimData {
  std::vector<AhrsSample> samples;
  std::vector<Quat> truth;  // q_n_b
  Vec3 m_E_n;
};

inline Quat quat_from_euler(double roll, double pitch, double yaw) {
  return Quat(Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
              Eigen::AngleAxisd(roll, Vec3::UnitX()));
}

inline SimData simulate(const SimConfig& c, const std::function<Quat(double)>& attitude) {
  SimData d;
  const double dt = 1.0 / c.rate_hz;
  const std::size_t n = static_cast<std::size_t>(c.duration_s * c.rate_hz);
  d.m_E_n = c.F_uT * Vec3(std::cos(c.dip_rad) * std::cos(c.declination_rad),
                          std::cos(c.dip_rad) * std::sin(c.declination_rad), std::sin(c.dip_rad));
  std::mt19937_64 rng(c.seed);
  std::normal_distribution<double> N(0.0, 1.0);
  const auto noise3 = [&](double s) { return Vec3(s * N(rng), s * N(rng), s * N(rng)); };
  const double g = 9.80665;
  Quat q_prev = attitude(0.0).normalized();
  for (std::size_t k = 0; k < n; ++k) {
    const double t = double(k) * dt;
    const Quat q = attitude(t).normalized();
    AhrsSample s;
    s.dt_s = k ? dt : 0.0;
    Quat dq = q_prev.conjugate() * q;
    if (dq.w() < 0) dq.coeffs() = -dq.coeffs();
    const Eigen::AngleAxisd aa(dq);
    const Vec3 w_b = k ? Vec3(aa.angle() * aa.axis() / dt) : Vec3::Zero();
    s.gyr_s = w_b + c.bias_b + noise3(c.gyro_noise / std::sqrt(dt));
    const Mat3 C_b_n = q.toRotationMatrix().transpose();
    const Vec3 a_n = c.lin_acc_n ? c.lin_acc_n(t) : Vec3::Zero();
    s.acc_s = C_b_n * (a_n - Vec3(0, 0, g)) + noise3(c.acc_noise);
    const Vec3 m_A = c.anomaly_n ? c.anomaly_n(t) : Vec3::Zero();
    const Vec3 b_m = c.iron_b ? c.iron_b(t) : Vec3::Zero();
    const Mat3 C_b_n_mag =
        c.mag_delay_s > 0.0 ? Mat3(attitude(t - c.mag_delay_s).normalized().toRotationMatrix().transpose()) : C_b_n;
    s.mag_s = magnetometer_measurement(C_b_n_mag, d.m_E_n, m_A, b_m, Mat3::Zero()) + noise3(c.mag_noise);
    d.samples.push_back(s);
    d.truth.push_back(q);
    q_prev = q;
  }
  return d;
}

/// Attitude error of the estimate in NED (C_n_b_est = (I + [e x]) C_n_b_true): rotation vector, rad.
inline Vec3 attitude_error_n(const Quat& q_est, const Quat& q_true) {
  Quat d = q_est * q_true.conjugate();
  if (d.w() < 0) d.coeffs() = -d.coeffs();
  const Eigen::AngleAxisd aa(d);
  return aa.angle() * aa.axis();
}

// ---- shared by the AHRS tests ----

inline std::vector<AhrsOutput> run(AhrsFilter& f, const std::vector<AhrsSample>& in) {
  std::vector<AhrsOutput> out(in.size());
  f.update(in, out);
  return out;
}
inline std::vector<AhrsOutput> run(const AhrsSettings& s, const std::vector<AhrsSample>& in) {
  AhrsFilter f(s);
  return run(f, in);
}

// Settings whose noise model matches the simulation exactly (white noise, no low-pass, no correlation inflation):
// the filter is then near-optimal and its covariance can be tested for consistency.
inline AhrsSettings matched(const SimConfig& c) {
  AhrsSettings s;
  s.params.gyro_noise_rad_s_sqrt_hz = c.gyro_noise;
  s.params.gyro_bias_rw_rad_s2_sqrt_hz = 1e-7;
  s.params.gyro_scale_sigma = 0.0;
  s.params.gyro_heading_scale_sigma = 0.0;
  s.params.acc_tau_s = 0.0;
  s.params.acc_sigma_rad = c.acc_noise / 9.80665;
  s.params.acc_lin_gain = 0.0;
  s.params.acc_rate_gain_s = 0.0;
  const double H = c.F_uT * std::cos(c.dip_rad);
  s.params.mag_heading_sigma_rad = c.mag_noise / H;
  s.params.mag_corr_time_s = 0.0;
  s.params.mag_vector_sigma_rel = c.mag_noise / c.F_uT;
  s.declination_rad = c.declination_rad;
  return s;
}

// A rotating and tilting body: heading turns at 20 deg/s, roll and pitch oscillate by 20 and 15 deg (coning).
inline Quat coning(double t) { return quat_from_euler(0.35 * std::sin(0.9 * t), 0.26 * std::cos(0.7 * t), 0.35 * t); }

inline double heading_error_deg(const Quat& est, const Quat& truth) {
  return rad_to_deg(std::abs(attitude_error_n(est, truth).z()));
}
inline double tilt_error_deg(const Quat& est, const Quat& truth) {
  return rad_to_deg(attitude_error_n(est, truth).head<2>().norm());
}

// The largest tilt and heading errors from sample `from` on, deg.
inline double max_tilt_error_deg(const std::vector<AhrsOutput>& out, const std::vector<Quat>& truth, std::size_t from) {
  double m = 0;
  for (std::size_t i = from; i < out.size(); ++i) m = std::max(m, tilt_error_deg(out[i].q_n_b, truth[i]));
  return m;
}
inline double max_heading_error_deg(const std::vector<AhrsOutput>& out, const std::vector<Quat>& truth,
                                    std::size_t from) {
  double m = 0;
  for (std::size_t i = from; i < out.size(); ++i) m = std::max(m, heading_error_deg(out[i].q_n_b, truth[i]));
  return m;
}

}  // namespace maghead::test
