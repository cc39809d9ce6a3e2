// Levelling, eq. (6.6) and (6.7), and the measurement model (6.9) with its inverse.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "maghead/attitude.hpp"
#include "maghead/conventions.hpp"
#include "maghead/field.hpp"
#include "maghead/heading.hpp"
#include "maghead/sensor_model.hpp"

namespace maghead {
namespace {

constexpr double kHeadingTol_rad = 1e-12;  // error-free geometry: only rounding

TEST(Heading, LevelErrorFreeSensorGivesYawOverAllYaws) {
  const Vec3 m_n = field_ned(48.0, deg_to_rad(-7), deg_to_rad(65));
  const double D = deg_to_rad(-7);
  for (int k = 0; k < 3600; ++k) {
    const double yaw = deg_to_rad(k * 0.1);
    const Vec3 m_b = dcm_body_from_nav({0, 0, yaw}) * m_n;
    const auto h = magnetic_heading(m_b, 0, 0);
    // Magnetic heading = yaw - declination; true heading = yaw.
    EXPECT_NEAR(wrap_difference_rad(h.heading_rad - (yaw - D)), 0.0, kHeadingTol_rad) << k;
    EXPECT_NEAR(wrap_difference_rad(true_heading_rad(h.heading_rad, D) - yaw), 0.0, kHeadingTol_rad);
    EXPECT_GE(h.heading_rad, 0.0);
    EXPECT_LT(h.heading_rad, kTwoPi);
    EXPECT_NEAR(h.horizontal, 48.0 * std::cos(deg_to_rad(65)), 1e-12);
  }
}

TEST(Heading, TiltedErrorFreeSensorGivesYaw) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> roll(-kPi, kPi), pitch(-1.5, 1.5), yaw(0, kTwoPi);
  const Vec3 m_n = field_ned(50.0, 0.0, deg_to_rad(70));
  for (int i = 0; i < 10000; ++i) {
    const Euler e{roll(rng), pitch(rng), yaw(rng)};
    const auto h = magnetic_heading(dcm_body_from_nav(e) * m_n, e.roll_rad, e.pitch_rad);
    // Heading error grows as 1/cos(pitch) of rounding near the vertical: 1e-10 covers |pitch| <= 86 deg.
    EXPECT_NEAR(heading_error_rad(h.heading_rad, e.yaw_rad), 0.0, 1e-10);
  }
}

TEST(Heading, LevellingInvertsSpecificForceAtRest) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> roll(-3.1, 3.1), pitch(-1.5, 1.5), yaw(0, kTwoPi);
  for (int i = 0; i < 10000; ++i) {
    const Euler e{roll(rng), pitch(rng), yaw(rng)};
    const Vec3 f_b = dcm_body_from_nav(e) * Vec3(0, 0, -9.80665);
    const RollPitch rp = level_from_specific_force(f_b);
    EXPECT_NEAR(wrap_difference_rad(rp.roll_rad - e.roll_rad), 0.0, 1e-10);
    EXPECT_NEAR(rp.pitch_rad, e.pitch_rad, 1e-12);
  }
  // Level and at rest: f_b = (0, 0, -g).
  const RollPitch level = level_from_specific_force(Vec3(0, 0, -1));
  EXPECT_EQ(level.roll_rad, 0.0);
  EXPECT_EQ(level.pitch_rad, 0.0);
  // Upside down: roll is +180 deg, inside (-180, 180].
  EXPECT_EQ(level_from_specific_force(Vec3(0, 0, 1)).roll_rad, kPi);
}

TEST(Heading, ErrorWrap) {
  EXPECT_NEAR(heading_error_rad(deg_to_rad(1), deg_to_rad(359)), deg_to_rad(2), 1e-12);
  EXPECT_NEAR(heading_error_rad(deg_to_rad(359), deg_to_rad(1)), deg_to_rad(-2), 1e-12);
  EXPECT_EQ(heading_error_rad(kPi, 0.0), kPi);
  EXPECT_EQ(heading_error_rad(0.0, kPi), kPi);
}

TEST(SensorModel, CalibrationInvertsMeasurementModel) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-0.05, 0.05), yaw(0, kTwoPi);
  Mat3 M;
  M << u(rng), u(rng), u(rng), u(rng), u(rng), u(rng), u(rng), u(rng), u(rng);
  const Vec3 b(3.0, -2.0, 1.5), m_n = field_ned(50, 0.1, 1.1);
  MagCalibration cal{b, Mat3::Identity() + M};
  for (int i = 0; i < 100; ++i) {
    const Mat3 C = dcm_body_from_nav({u(rng) * 10, u(rng) * 10, yaw(rng)});
    const Vec3 meas = magnetometer_measurement(C, m_n, Vec3::Zero(), b, M);
    EXPECT_LT((apply_calibration(cal, meas) - C * m_n).norm(), 1e-12);
  }
}

TEST(SensorModel, NoiseHasRequestedSigma) {
  std::mt19937_64 rng(1);
  const int n = 200000;
  double s2 = 0.0, mean = 0.0;
  const Vec3 clean =
      magnetometer_measurement(Mat3::Identity(), Vec3(10, 0, 0), Vec3::Zero(), Vec3::Zero(), Mat3::Zero());
  for (int i = 0; i < n; ++i) {
    const Vec3 d =
        magnetometer_measurement(Mat3::Identity(), Vec3(10, 0, 0), Vec3::Zero(), Vec3::Zero(), Mat3::Zero(), 0.3, rng) -
        clean;
    mean += d.y();
    s2 += d.y() * d.y();
  }
  mean /= n;
  // Sample standard deviation of n Gaussian draws: relative error ~ 1/sqrt(2n) = 0.16%; allow 5 sigma.
  EXPECT_NEAR(std::sqrt(s2 / n), 0.3, 0.3 * 5 / std::sqrt(2.0 * n));
  EXPECT_NEAR(mean, 0.0, 5 * 0.3 / std::sqrt(n));
}

}  // namespace
}  // namespace maghead
