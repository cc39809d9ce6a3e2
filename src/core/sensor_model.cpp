#include "maghead/sensor_model.hpp"

namespace maghead {

Vec3 magnetometer_measurement(const Mat3& C_b_n, const Vec3& m_E_n, const Vec3& m_A_n, const Vec3& hard_iron_b,
                              const Mat3& soft_iron_M) noexcept {
  const Vec3 m_b = C_b_n * (m_E_n + m_A_n);
  return hard_iron_b + m_b + soft_iron_M * m_b;
}

Vec3 magnetometer_measurement(const Mat3& C_b_n, const Vec3& m_E_n, const Vec3& m_A_n, const Vec3& hard_iron_b,
                              const Mat3& soft_iron_M, double noise_sigma, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, noise_sigma);
  Vec3 m = magnetometer_measurement(C_b_n, m_E_n, m_A_n, hard_iron_b, soft_iron_M);
  if (noise_sigma > 0.0) {
    m.x() += n(rng);
    m.y() += n(rng);
    m.z() += n(rng);
  }
  return m;
}

Vec3 apply_calibration(const Mat3& correction, const Vec3& hard_iron_s, const Vec3& m_m_b) noexcept {
  return correction * (m_m_b - hard_iron_s);
}

Vec3 apply_calibration(const MagCalibration& cal, const Vec3& m_m_b) {
  return apply_calibration(cal.correction(), cal.hard_iron_s, m_m_b);
}

}  // namespace maghead
