#pragma once
// A simulated level swing of a vehicle: yaw through 360 deg (several turns), roll and pitch within a bound, the
// magnetometer by the measurement model (eq. 6.9) with hard and soft iron and noise, and the accelerometer's
// specific force f_b = C_b_n (0, 0, -g) with noise.
#include <cmath>
#include <random>
#include <vector>

#include "maghead/attitude.hpp"
#include "maghead/conventions.hpp"
#include "maghead/sensor_model.hpp"

namespace maghead::test {

struct LevelSwing {
  std::vector<Vec3> m_m_b, f_b;
  std::vector<Mat3> C_b_n;
  std::vector<double> yaw_rad;
};

/// n samples, yaw turning `turns` times through 360 deg with a random jitter, roll and pitch slowly varying within
/// +/- tilt_max_rad (sums of two sines of random phase), noise sigma_m on the magnetometer, sigma_f (in g) on the
/// accelerometer.
inline LevelSwing simulate_level_swing(std::size_t n, const Vec3& m_n, const Vec3& b, const Mat3& M, double sigma_m,
                                       double tilt_max_rad, unsigned seed, double turns = 3.0, double sigma_f = 0.002) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> phase(0.0, kTwoPi);
  std::normal_distribution<double> nf(0.0, sigma_f);
  const double p1 = phase(rng), p2 = phase(rng), p3 = phase(rng), p4 = phase(rng);
  LevelSwing s;
  for (std::size_t i = 0; i < n; ++i) {
    const double u = static_cast<double>(i) / static_cast<double>(n);
    const double yaw = std::remainder(kTwoPi * turns * u, kTwoPi);
    const double roll = 0.5 * tilt_max_rad * (std::sin(17.0 * kTwoPi * u + p1) + std::sin(5.0 * kTwoPi * u + p2));
    const double pitch = 0.5 * tilt_max_rad * (std::sin(11.0 * kTwoPi * u + p3) + std::sin(3.0 * kTwoPi * u + p4));
    const Mat3 C = dcm_body_from_nav({roll, pitch, yaw});
    s.C_b_n.push_back(C);
    s.yaw_rad.push_back(yaw);
    s.m_m_b.push_back(magnetometer_measurement(C, m_n, Vec3::Zero(), b, M, sigma_m, rng));
    s.f_b.push_back(C * Vec3(0.0, 0.0, -1.0) + Vec3(nf(rng), nf(rng), nf(rng)));
  }
  return s;
}

}  // namespace maghead::test
