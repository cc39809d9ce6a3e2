// Numerical guards near the singular geometries: continuous where defined, flagged where not (issue 7).
#include <gtest/gtest.h>

#include <cmath>

#include "maghead/attitude.hpp"
#include "maghead/conventions.hpp"
#include "maghead/field.hpp"
#include "maghead/heading.hpp"
#include "maghead/scenario.hpp"

namespace maghead {
namespace {

TEST(Guards, HeadingContinuousAsPitchApproachesNinety) {
  // Error-free: heading equals yaw for every pitch short of 90 deg. The rounding error of eq. (6.6) grows like
  // eps / cos(pitch); at 90 - 1e-6 deg (cos = 1.7e-8) that is ~1e-8 rad, so 1e-7 rad bounds the whole sweep.
  constexpr double kTol_rad = 1e-7;
  const Vec3 m_n = field_ned(50.0, 0.0, deg_to_rad(60));
  for (const double yaw_deg : {0.0, 45.0, 170.0, 300.0}) {
    for (const double off_deg : {1.0, 1e-2, 1e-4, 1e-6}) {
      for (const double sign : {1.0, -1.0}) {
        const Euler e{deg_to_rad(20), sign * deg_to_rad(90 - off_deg), deg_to_rad(yaw_deg)};
        const auto h = magnetic_heading(dcm_body_from_nav(e) * m_n, e.roll_rad, e.pitch_rad);
        EXPECT_NEAR(heading_error_rad(h.heading_rad, e.yaw_rad), 0.0, kTol_rad) << yaw_deg << " " << off_deg;
      }
    }
  }
}

TEST(Guards, PitchNinetyIsReportedUndefined) {
  Scenario s;
  s.field_magnitude_uT = 50;
  s.dip_rad = deg_to_rad(60);
  s.attitude.pitch_rad = kPi / 2;
  EXPECT_FALSE(run_scenario(s).heading_defined);
  s.attitude.pitch_rad = -kPi / 2;
  EXPECT_FALSE(run_scenario(s).heading_defined);
  s.attitude.pitch_rad = deg_to_rad(89.99);
  EXPECT_TRUE(run_scenario(s).heading_defined);
}

TEST(Guards, HeadingContinuousAsHorizontalFieldVanishes) {
  // Dip -> 90 deg: H = F cos(dip) -> 0; the heading stays exact (error-free) while H/F is far above the 1e-9
  // threshold, and is flagged undefined at exactly 90 deg.
  Scenario s;
  s.field_magnitude_uT = 50;
  s.attitude = {0.1, -0.2, deg_to_rad(77)};
  for (const double off_deg : {1.0, 1e-2, 1e-4}) {
    s.dip_rad = deg_to_rad(90 - off_deg);
    const ScenarioResult r = run_scenario(s);
    ASSERT_TRUE(r.heading_defined) << off_deg;
    // Rounding of the field components (~1e-16 F) relative to H = F sin(off): 1e-16 / 1.7e-6 < 1e-9 rad.
    EXPECT_NEAR(r.heading_error_rad, 0.0, 1e-9) << off_deg;
  }
  s.dip_rad = kPi / 2;
  const ScenarioResult r = run_scenario(s);
  EXPECT_FALSE(r.heading_defined);
  EXPECT_NE(std::string(r.undefined_reason).find("horizontal"), std::string::npos);
  s.field_magnitude_uT = 0;
  EXPECT_FALSE(run_scenario(s).heading_defined);
}

TEST(Guards, OverflowingHardIronIsNotCalledAZeroField) {
  // Issue 15 item 6: a 1e300 uT hard iron overflows the norm; the reason must say so, not "horizontal field zero".
  Scenario s = Scenario::example_6_1();
  s.hard_iron_b_uT = Vec3(1e300, 1e300, 1e300);
  const ScenarioResult r = run_scenario(s);
  EXPECT_FALSE(r.heading_defined);
  EXPECT_NE(std::string(r.undefined_reason).find("too large"), std::string::npos) << r.undefined_reason;
  EXPECT_EQ(std::string(r.undefined_reason).find("zero"), std::string::npos) << r.undefined_reason;
}

TEST(Guards, HeadingWrapsContinuouslyThroughNorth) {
  // Crossing north: headings just either side of 0/360 differ by the step, not by 360.
  const Vec3 m_n = field_ned(50.0, 0.0, deg_to_rad(60));
  double prev = magnetic_heading(dcm_body_from_nav({0, 0, deg_to_rad(-0.5)}) * m_n, 0, 0).heading_rad;
  for (int k = -49; k <= 50; ++k) {
    const double yaw = deg_to_rad(k * 0.01);
    const double h = magnetic_heading(dcm_body_from_nav({0, 0, yaw}) * m_n, 0, 0).heading_rad;
    EXPECT_GE(h, 0.0);
    EXPECT_LT(h, kTwoPi);
    EXPECT_NEAR(wrap_difference_rad(h - prev), deg_to_rad(0.01), 1e-12);
    prev = h;
  }
}

}  // namespace
}  // namespace maghead
