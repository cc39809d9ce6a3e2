// Property tests of eq. (2.22): orthonormality, det +1, Euler round trip, gimbal lock without NaN.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "maghead/attitude.hpp"
#include "maghead/conventions.hpp"

namespace maghead {
namespace {

constexpr double kOrthoTol = 1e-14;         // |C C^T - I| for products of 3 rotations in double precision
constexpr double kRoundTripTol_rad = 1e-9;  // asin near |pitch| = 80 deg loses ~1/cos(pitch) of 1e-16 relative

TEST(Attitude, OrthonormalDetPlusOneOverRandomAttitudes) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  for (int i = 0; i < 10000; ++i) {
    const Mat3 C = dcm_body_from_nav({u(rng), u(rng), u(rng)});
    EXPECT_LT((C * C.transpose() - Mat3::Identity()).cwiseAbs().maxCoeff(), kOrthoTol);
    EXPECT_NEAR(C.determinant(), 1.0, kOrthoTol);
  }
}

TEST(Attitude, EulerRoundTrip) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> roll(-kPi, kPi), pitch(-1.4, 1.4), yaw(0.0, kTwoPi);
  for (int i = 0; i < 10000; ++i) {
    const Euler e{roll(rng), pitch(rng), yaw(rng)};
    const auto back = euler_from_dcm(dcm_body_from_nav(e));
    ASSERT_FALSE(back.gimbal_lock);
    EXPECT_NEAR(wrap_difference_rad(back.euler.roll_rad - e.roll_rad), 0.0, kRoundTripTol_rad);
    EXPECT_NEAR(back.euler.pitch_rad, e.pitch_rad, kRoundTripTol_rad);
    EXPECT_NEAR(wrap_difference_rad(back.euler.yaw_rad - e.yaw_rad), 0.0, kRoundTripTol_rad);
  }
}

TEST(Attitude, OutputRanges) {
  const auto r = euler_from_dcm(dcm_body_from_nav({kPi, 0.3, -0.5}));
  EXPECT_GT(r.euler.roll_rad, -kPi);
  EXPECT_LE(r.euler.roll_rad, kPi);
  EXPECT_GE(r.euler.yaw_rad, 0.0);
  EXPECT_LT(r.euler.yaw_rad, kTwoPi);
  EXPECT_NEAR(r.euler.yaw_rad, kTwoPi - 0.5, 1e-12);
}

TEST(Attitude, GimbalLockGivesSameMatrixAndNoNaN) {
  for (const double pitch : {kPi / 2, -kPi / 2}) {
    const Euler e{0.3, pitch, 1.1};
    const Mat3 C = dcm_body_from_nav(e);
    const auto r = euler_from_dcm(C);
    EXPECT_TRUE(r.gimbal_lock);
    EXPECT_EQ(r.euler.roll_rad, 0.0);
    EXPECT_TRUE(std::isfinite(r.euler.yaw_rad));
    // Documented: yaw carries yaw - roll at +90 deg, yaw + roll at -90 deg.
    EXPECT_NEAR(r.euler.yaw_rad, pitch > 0 ? 1.1 - 0.3 : 1.1 + 0.3, 1e-9);
    EXPECT_LT((dcm_body_from_nav(r.euler) - C).cwiseAbs().maxCoeff(), 1e-9);
  }
  // Rounding that pushes |C(0,2)| above 1 is clamped.
  Mat3 C = dcm_body_from_nav({0, kPi / 2, 0});
  C(0, 2) = -1.0 - 1e-15;
  const auto r = euler_from_dcm(C);
  EXPECT_TRUE(std::isfinite(r.euler.pitch_rad));
  EXPECT_TRUE(r.gimbal_lock);
}

}  // namespace
}  // namespace maghead
