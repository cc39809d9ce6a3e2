// Pins every statement of include/maghead/conventions.hpp numerically.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "maghead/attitude.hpp"
#include "maghead/conventions.hpp"
#include "maghead/field.hpp"
#include "maghead/heading.hpp"

namespace maghead {
namespace {

constexpr double kTol = 1e-12;  // exact trigonometry of 0 and 90 deg, up to rounding
const Vec3 kNorth(1, 0, 0), kEast(0, 1, 0), kDown(0, 0, 1);

TEST(Conventions, DestinationLeftSourceRight) {
  // v_b = C_b_n v_n: with yaw +90 deg (facing east) the nav east axis is body x (forward).
  const Mat3 C_b_n = dcm_body_from_nav({0, 0, deg_to_rad(90)});
  EXPECT_TRUE((C_b_n * kEast).isApprox(Vec3(1, 0, 0), kTol));
  // and north lies to the left, i.e. body -y.
  EXPECT_TRUE((C_b_n * kNorth).isApprox(Vec3(0, -1, 0), kTol));
  // C_n_b = C_b_n^T maps body back to nav, and C_a_c = C_a_b C_b_c composes.
  const Mat3 C_n_b = C_b_n.transpose();
  EXPECT_TRUE((C_n_b * Vec3(1, 0, 0)).isApprox(kEast, kTol));
  EXPECT_TRUE((C_n_b * C_b_n).isApprox(Mat3::Identity(), kTol));
}

TEST(Conventions, NedAndFrdAxes) {
  // Pitch +90 deg (nose up): body x points up = nav -down.
  const Mat3 C_pitch = dcm_body_from_nav({0, deg_to_rad(90), 0});
  EXPECT_NEAR((C_pitch.transpose() * Vec3(1, 0, 0) - (-kDown)).norm(), 0.0, kTol);
  // Roll +90 deg (right wing down): body y (right) points down.
  const Mat3 C_roll = dcm_body_from_nav({deg_to_rad(90), 0, 0});
  EXPECT_NEAR((C_roll.transpose() * Vec3(0, 1, 0) - kDown).norm(), 0.0, kTol);
  // Level body: body z is nav down.
  EXPECT_TRUE(dcm_body_from_nav({0, 0, 0}).isApprox(Mat3::Identity(), kTol));
}

TEST(Conventions, HeadingIsClockwiseFromNorth) {
  // A level sensor facing east (yaw 90 deg) sees the north-pointing field on its left (-y): heading 90 deg.
  const Vec3 m_n(20, 0, 40);
  const Vec3 m_b = dcm_body_from_nav({0, 0, deg_to_rad(90)}) * m_n;
  EXPECT_NEAR(rad_to_deg(magnetic_heading(m_b, 0, 0).heading_rad), 90.0, 1e-10);
}

TEST(Conventions, DeclinationPositiveEastDipPositiveDown) {
  const Vec3 m = field_ned(1.0, deg_to_rad(10), deg_to_rad(60));
  EXPECT_GT(m.y(), 0.0);  // east component for positive declination
  EXPECT_GT(m.z(), 0.0);  // down component for positive dip
  // True heading = magnetic + declination (6.7): facing magnetic north with D = +10 is facing 10 deg true.
  EXPECT_NEAR(rad_to_deg(true_heading_rad(0.0, deg_to_rad(10))), 10.0, 1e-12);
}

TEST(Conventions, HeadingRangeWrap) {
  EXPECT_EQ(wrap_heading_deg(0.0), 0.0);
  EXPECT_FALSE(std::signbit(wrap_heading_deg(-0.0)));
  EXPECT_EQ(wrap_heading_deg(360.0), 0.0);
  EXPECT_EQ(wrap_heading_deg(720.0), 0.0);
  EXPECT_NEAR(wrap_heading_deg(-90.0), 270.0, kTol);
  const double below = std::nextafter(360.0, 0.0);
  EXPECT_EQ(wrap_heading_deg(below), below);
  // A tiny negative angle would round to exactly 360 after adding the period: it must come out as 0.
  EXPECT_EQ(wrap_heading_deg(-1e-300), 0.0);
  EXPECT_LT(wrap_heading_rad(-1e-300), kTwoPi);
  EXPECT_GE(wrap_heading_rad(-1e-17), 0.0);
  EXPECT_LT(wrap_heading_rad(-1e-17), kTwoPi);
}

TEST(Conventions, DifferenceRangeWrap) {
  EXPECT_EQ(wrap_difference_deg(180.0), 180.0);   // +180 is inside (-180, 180]
  EXPECT_EQ(wrap_difference_deg(-180.0), 180.0);  // -180 is not
  EXPECT_NEAR(wrap_difference_deg(190.0), -170.0, kTol);
  EXPECT_NEAR(wrap_difference_deg(-190.0), 170.0, kTol);
  EXPECT_EQ(wrap_difference_deg(0.0), 0.0);
  EXPECT_FALSE(std::signbit(wrap_difference_deg(-0.0)));
  EXPECT_NEAR(wrap_difference_deg(359.0), -1.0, kTol);
  EXPECT_EQ(wrap_difference_rad(kPi), kPi);
  EXPECT_EQ(wrap_difference_rad(-kPi), kPi);
}

}  // namespace
}  // namespace maghead
