#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "fast_trig.hpp"

namespace maghead::detail {
namespace {

// The fit's error bound is 8.9e-12 rad (gen_atan_coeffs.py); 1e-11 adds the rounding of the reduction (~1e-16).
constexpr double kAtan2Tol_rad = 1e-11;
// sin/cos series truncation < 3e-14 (fast_trig.hpp); rounding adds a few ulp of 1.
constexpr double kSinCosTol = 3.5e-14;

TEST(FastTrig, Atan2MatchesLibmEverywhere) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_real_distribution<double> e(-30.0, 30.0);
  double worst = 0;
  for (int i = 0; i < 200000; ++i) {
    const double y = u(rng) * std::pow(10.0, e(rng) * (i % 2)), x = u(rng);
    worst = std::max(worst, std::abs(fast_atan2(y, x) - std::atan2(y, x)));
  }
  EXPECT_LT(worst, kAtan2Tol_rad);
  // Octant borders and reduction switch points.
  for (double y : {0.0, 1.0, -1.0, 0.41421356237309503, 0.41421356237309515, 1e-300})
    for (double x : {1.0, -1.0, 0.5, 1e-300, 2.414213562373095})
      EXPECT_NEAR(fast_atan2(y, x), std::atan2(y, x), kAtan2Tol_rad) << y << " " << x;
}

TEST(FastTrig, Atan2SignedZerosAndAxesAsLibm) {
  for (double y : {0.0, -0.0})
    for (double x : {0.0, -0.0, 1.0, -1.0}) {
      EXPECT_EQ(fast_atan2(y, x), std::atan2(y, x)) << y << " " << x;
      EXPECT_EQ(std::signbit(fast_atan2(y, x)), std::signbit(std::atan2(y, x))) << y << " " << x;
    }
  EXPECT_DOUBLE_EQ(fast_atan2(1.0, 0.0), std::atan2(1.0, 0.0));
  EXPECT_DOUBLE_EQ(fast_atan2(-1.0, 0.0), std::atan2(-1.0, 0.0));
  EXPECT_DOUBLE_EQ(fast_atan2(-1e-9, -1.0), std::atan2(-1e-9, -1.0));
}

TEST(FastTrig, BranchFreeAtan2AndPairMatchLibm) {
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(-1.0, 1.0), e(-20.0, 20.0);
  double worst = 0, worst_pair = 0;
  for (int i = 0; i < 200000; ++i) {
    const double s1 = std::pow(10.0, e(rng)), s2 = std::pow(10.0, e(rng));
    const double y1 = u(rng) * s1, x1 = u(rng) * s1, y2 = u(rng) * s2, x2 = u(rng) * s2;
    worst = std::max(worst, std::abs(fast_atan2_finite(y1, x1) - std::atan2(y1, x1)));
    double a1, a2;
    fast_atan2_pair(y1, x1, y2, x2, a1, a2);
    worst_pair = std::max({worst_pair, std::abs(a1 - std::atan2(y1, x1)), std::abs(a2 - std::atan2(y2, x2))});
  }
  EXPECT_LT(worst, kAtan2Tol_rad);
  EXPECT_LT(worst_pair, kAtan2Tol_rad);
  // Signed zeros and axes, as libm, without the libm fallback of fast_atan2.
  for (double y : {0.0, -0.0, 1.0, -1.0})
    for (double x : {0.0, -0.0, 1.0, -1.0}) {
      EXPECT_EQ(fast_atan2_finite(y, x), std::atan2(y, x)) << y << " " << x;
      EXPECT_EQ(std::signbit(fast_atan2_finite(y, x)), std::signbit(std::atan2(y, x))) << y << " " << x;
      double a1, a2;
      fast_atan2_pair(y, x, x, y, a1, a2);
      EXPECT_EQ(a1, std::atan2(y, x)) << y << " " << x;
      EXPECT_EQ(a2, std::atan2(x, y)) << y << " " << x;
    }
}

TEST(FastTrig, BranchFreeSinCosMatchesLibmInEveryQuadrant) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(-kSinCosReducedLimit, kSinCosReducedLimit);
  double worst = 0;
  for (int i = 0; i < 200000; ++i) {
    const double x = i % 2 ? u(rng) : u(rng) * 1e-4;
    double s, c;
    fast_sincos_reduced(x, s, c);
    // The reduction by pi/2 loses ~|x| * 1e-16 absolutely: 1e-11 at 1e5 rad.
    const double tol = kSinCosTol + std::abs(x) * 2e-16;
    worst = std::max(worst, (std::abs(s - std::sin(x)) + std::abs(c - std::cos(x))) / tol);
  }
  EXPECT_LT(worst, 1.0);
  for (int k = -8; k <= 8; ++k) {  // the quadrant boundaries
    const double x = k * kFastHalfPi;
    double s, c;
    fast_sincos_reduced(x, s, c);
    EXPECT_NEAR(s, std::sin(x), 1e-15) << k;
    EXPECT_NEAR(c, std::cos(x), 1e-15) << k;
  }
}

TEST(FastTrig, SinCosMatchLibm) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-100.0, 100.0);
  double worst = 0;
  for (int i = 0; i < 200000; ++i) {
    const double x = u(rng);
    double s, c;
    fast_sincos(x, s, c);
    worst = std::max({worst, std::abs(s - std::sin(x)), std::abs(c - std::cos(x))});
  }
  EXPECT_LT(worst, kSinCosTol);
  for (double x : {0.0, -0.0, 1.5707963267948966, -3.141592653589793, 1e5 - 0.5, 1e6, -1e12}) {
    double s, c;
    fast_sincos(x, s, c);
    EXPECT_NEAR(s, std::sin(x), 1e-12) << x;
    EXPECT_NEAR(c, std::cos(x), 1e-12) << x;
  }
}

}  // namespace
}  // namespace maghead::detail
