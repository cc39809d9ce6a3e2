#pragma once
// Simulated calibration recordings: the project's measurement model (eq. 6.9, magnetometer_measurement) at
// random attitudes, from known truth.
#include <cmath>
#include <random>
#include <vector>

#include "maghead/attitude.hpp"
#include "maghead/conventions.hpp"
#include "maghead/sensor_model.hpp"

namespace maghead::test {

struct Recording {
  std::vector<Vec3> m_m_b;
  std::vector<Mat3> C_b_n;
};

/// Euler angles with the Haar (uniform) distribution of rotations: yaw and roll uniform, sin(pitch) uniform.
inline Euler uniform_attitude(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  return {kPi * u(rng), std::asin(u(rng)), kPi * u(rng)};
}

/// n samples at attitudes drawn by `attitude(rng)`, field m_n (NED), hard iron b, soft iron M (W = I + M), noise
/// sigma on each axis.
template <class AttitudeGen>
Recording simulate(std::size_t n, const Vec3& m_n, const Vec3& b, const Mat3& M, double sigma, unsigned seed,
                   AttitudeGen attitude) {
  std::mt19937_64 rng(seed);
  Recording r;
  for (std::size_t i = 0; i < n; ++i) {
    const Mat3 C = dcm_body_from_nav(attitude(rng));
    r.C_b_n.push_back(C);
    r.m_m_b.push_back(magnetometer_measurement(C, m_n, Vec3::Zero(), b, M, sigma, rng));
  }
  return r;
}

inline Recording simulate_uniform(std::size_t n, const Vec3& m_n, const Vec3& b, const Mat3& M, double sigma,
                                  unsigned seed) {
  return simulate(n, m_n, b, M, sigma, seed, [](std::mt19937_64& g) { return uniform_attitude(g); });
}

}  // namespace maghead::test
