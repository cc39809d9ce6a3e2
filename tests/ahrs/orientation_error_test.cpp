// BROAD's error metric and the frame conversion, against analytic cases.
#include "maghead/orientation_error.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "maghead/axes.hpp"
#include "maghead/conventions.hpp"

namespace maghead {
namespace {

constexpr double kAngleTol_rad = 1e-12;  // a few ulps of the trigonometry

Quat axis_angle(double angle, const Vec3& axis) { return Quat(Eigen::AngleAxisd(angle, axis.normalized())); }

TEST(OrientationError, RotationAboutTheVerticalIsAllHeading) {
  const Quat ref = axis_angle(0.7, Vec3(1, 2, 3));
  const Quat est = axis_angle(0.3, Vec3::UnitZ()) * ref;  // q_diff = rotation of 0.3 rad about the earth vertical
  const auto e = orientation_error(est, ref);
  EXPECT_NEAR(e.heading_rad, 0.3, kAngleTol_rad);
  EXPECT_NEAR(e.inclination_rad, 0.0, 1e-7);  // acos near 1: sqrt(eps) resolution
  EXPECT_NEAR(e.total_rad, 0.3, kAngleTol_rad);
}

// The signed heading error: positive for an estimate turned about the earth's third axis (NED down: its heading
// the larger), either sign of either quaternion, and the heading error's magnitude.
TEST(OrientationError, SignedHeadingFollowsTheTurnAboutTheThirdAxis) {
  const Quat ref = axis_angle(0.7, Vec3(1, 2, 3));
  for (const double a : {0.3, -0.3, 3.0, -3.0}) {
    const Quat est = axis_angle(0.1, Vec3(1, -1, 0)) * axis_angle(a, Vec3::UnitZ()) * ref;
    Quat neg = est;
    neg.coeffs() = -neg.coeffs();
    for (const Quat& q : {est, neg}) {
      const auto e = orientation_error(q, ref);
      EXPECT_NEAR(e.heading_signed_rad, a, kAngleTol_rad) << a;
      EXPECT_NEAR(std::abs(e.heading_signed_rad), e.heading_rad, kAngleTol_rad) << a;
    }
  }
}

TEST(OrientationError, RotationAboutAHorizontalAxisIsAllInclination) {
  const Quat ref = axis_angle(1.2, Vec3(-1, 0.5, 2));
  const Quat est = axis_angle(0.2, Vec3(1, 1, 0)) * ref;
  const auto e = orientation_error(est, ref);
  EXPECT_NEAR(e.heading_rad, 0.0, kAngleTol_rad);
  EXPECT_NEAR(e.inclination_rad, 0.2, kAngleTol_rad);
  EXPECT_NEAR(e.total_rad, 0.2, kAngleTol_rad);
}

TEST(OrientationError, HeadingThenTiltDecomposes) {
  // q_diff = tilt(b) * yaw(a) about the earth axes: w = cos(a/2) cos(b/2), z = sin(a/2) cos(b/2) when the tilt
  // axis is horizontal, so heading = a, inclination = b, total = 2 acos(cos(a/2) cos(b/2)).
  const double a = 0.5, b = 0.25;
  const Quat d = axis_angle(b, Vec3::UnitX()) * axis_angle(a, Vec3::UnitZ());
  const auto e = orientation_error(d, Quat::Identity());
  EXPECT_NEAR(e.heading_rad, a, kAngleTol_rad);
  EXPECT_NEAR(e.inclination_rad, b, kAngleTol_rad);
  EXPECT_NEAR(e.total_rad, 2 * std::acos(std::cos(a / 2) * std::cos(b / 2)), kAngleTol_rad);
}

TEST(OrientationError, SignOfTheQuaternionsDoesNotMatter) {
  const Quat ref = axis_angle(2.0, Vec3(0.3, -1, 0.2));
  const Quat est = axis_angle(0.1, Vec3(0.2, 0.1, 1)) * ref;
  Quat neg = est;
  neg.coeffs() = -neg.coeffs();
  const auto e1 = orientation_error(est, ref), e2 = orientation_error(neg, ref);
  EXPECT_NEAR(e1.heading_rad, e2.heading_rad, kAngleTol_rad);
  EXPECT_NEAR(e1.total_rad, e2.total_rad, kAngleTol_rad);
}

TEST(OrientationError, ErrorsAreTheSameInEnuAndNed) {
  const SensorAxes axes = parse_sensor_axes("x,-y,-z");
  const Quat ref_enu = axis_angle(0.9, Vec3(1, -2, 0.5)), est_enu = axis_angle(0.2, Vec3(0.4, 0.3, 1)) * ref_enu;
  const auto e_enu = orientation_error(est_enu, ref_enu);
  const auto e_ned = orientation_error(nav_from_body_from_enu_sensor(est_enu, axes.C_b_s),
                                       nav_from_body_from_enu_sensor(ref_enu, axes.C_b_s));
  EXPECT_NEAR(e_enu.heading_rad, e_ned.heading_rad, kAngleTol_rad);
  EXPECT_NEAR(e_enu.inclination_rad, e_ned.inclination_rad, kAngleTol_rad);
  EXPECT_NEAR(e_enu.total_rad, e_ned.total_rad, kAngleTol_rad);
}

TEST(OrientationError, FluSensorLevelFacingEastIsHeading90) {
  // A level FLU sensor whose x points east: x -> E, y (left) -> N, z (up) -> U, so q_enu_s is the identity. The
  // body (forward = sensor x) then has heading 90 deg, roll = pitch = 0: q_n_b = rotation of +90 deg about down.
  const SensorAxes axes = parse_sensor_axes("x,-y,-z");
  const Quat q = nav_from_body_from_enu_sensor(Quat::Identity(), axes.C_b_s);
  const Quat expected = axis_angle(kPi / 2, Vec3::UnitZ());
  EXPECT_NEAR(std::abs(q.dot(expected)), 1.0, 1e-15);
  // v_n = q v_b: the body forward axis points east (0, 1, 0) in NED.
  EXPECT_NEAR((q * Vec3::UnitX() - Vec3::UnitY()).norm(), 0.0, 1e-15);
  // And back.
  const Quat back = enu_sensor_from_nav_body(q, axes.C_b_s);
  EXPECT_NEAR(std::abs(back.w()), 1.0, 1e-15);
}

}  // namespace
}  // namespace maghead
