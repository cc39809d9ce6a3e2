// Groves Example 6.1 reproduced at every intermediate step, to the digits printed in the seed
// (../shared/seed/example-6.1-magnetic-heading.txt; the figures are copied below so the test needs no ../shared).
#include <gtest/gtest.h>

#include "maghead/conventions.hpp"
#include "maghead/scenario.hpp"

namespace maghead {
namespace {

// The seed prints C_n^b to 9 decimals: half a unit in the last place.
constexpr double kDcmTol = 0.5e-9;
// Fields are printed to 8 decimals (uT).
constexpr double kFieldTol_uT = 0.5e-8;
// Headings: 24.34470099 deg and 34.64470099 deg (8 decimals); the error 4.644700992 deg (9 decimals).
constexpr double kHeadingTol_deg = 0.5e-8;
constexpr double kErrorTol_deg = 0.5e-9;
// The two atan2 arguments are printed to 5 decimals (uT); the radians of the heading to 9 decimals.
constexpr double kArgTol_uT = 0.5e-5;
constexpr double kHeadingTol_rad = 0.5e-9;
// Measured roll and pitch are printed to 9 decimals (rad).
constexpr double kAngleTol_rad = 0.5e-9;

class Example61 : public ::testing::Test {
 protected:
  Scenario s = Scenario::example_6_1();
  ScenarioResult r = run_scenario(s);
};

TEST_F(Example61, DcmNavToBody) {
  const double C[3][3] = {{0.861281226, 0.497260948, 0.104528},
                          {-0.505096681, 0.860270041, 0.069374},
                          {-0.055425555, -0.112547797, 0.992099}};
  // The third column is printed to 6 decimals only.
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(r.C_b_n(i, k), C[i][k], k == 2 ? 0.5e-6 : kDcmTol) << i << "," << k;
}

TEST_F(Example61, EarthField) {
  EXPECT_NEAR(r.earth_field_n.x(), 33.9482928, 0.5e-7);  // printed to 7 decimals
  EXPECT_NEAR(r.earth_field_n.y(), 5.98599997, kFieldTol_uT);
  EXPECT_NEAR(r.earth_field_n.z(), 28.92544244, kFieldTol_uT);
}

TEST_F(Example61, TotalFieldNav) {
  EXPECT_NEAR(r.total_field_n.x(), 35.9482928, 0.5e-7);
  EXPECT_NEAR(r.total_field_n.y(), 4.18599997, kFieldTol_uT);
  EXPECT_NEAR(r.total_field_n.z(), 31.92544244, kFieldTol_uT);
}

TEST_F(Example61, TotalFieldBody) {
  EXPECT_NEAR(r.total_field_b.x(), 36.38024145, kFieldTol_uT);
  EXPECT_NEAR(r.total_field_b.y(), -12.34146652, kFieldTol_uT);
  EXPECT_NEAR(r.total_field_b.z(), 29.20962962, kFieldTol_uT);
}

TEST_F(Example61, SoftIronFactor) {
  const double W[3][3] = {{1.012, -0.014, 0.006}, {-0.008, 1.007, 0.017}, {0.003, -0.019, 0.989}};
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(r.soft_iron_factor(i, k), W[i][k], 1e-15);
  const Vec3 w = r.soft_iron_factor * r.total_field_b;
  EXPECT_NEAR(w.x(), 37.16484265, kFieldTol_uT);
  EXPECT_NEAR(w.y(), -12.22233501, kFieldTol_uT);
  EXPECT_NEAR(w.z(), 29.23195228, kFieldTol_uT);
}

TEST_F(Example61, MagnetometerMeasurement) {
  EXPECT_NEAR(r.magnetometer_b.x(), 36.16484265, kFieldTol_uT);
  EXPECT_NEAR(r.magnetometer_b.y(), -12.72233501, kFieldTol_uT);
  EXPECT_NEAR(r.magnetometer_b.z(), 30.23195228, kFieldTol_uT);
}

TEST_F(Example61, MeasuredRollPitch) {
  EXPECT_NEAR(r.roll_measured_rad, 0.071558499, kAngleTol_rad);
  EXPECT_NEAR(r.pitch_measured_rad, -0.107337749, kAngleTol_rad);
}

TEST_F(Example61, MagneticHeading) {
  EXPECT_NEAR(r.heading_y, 14.85128, kArgTol_uT);
  EXPECT_NEAR(r.heading_x, 32.82364, kArgTol_uT);
  EXPECT_NEAR(r.magnetic_heading_rad, 0.424895188, kHeadingTol_rad);
  EXPECT_NEAR(rad_to_deg(r.magnetic_heading_rad), 24.34470099, kHeadingTol_deg);
}

TEST_F(Example61, TrueHeadingAndError) {
  EXPECT_NEAR(rad_to_deg(r.declination_used_rad), 10.3, 1e-12);
  EXPECT_NEAR(r.declination_used_rad, 0.179769, 0.5e-6);
  EXPECT_NEAR(rad_to_deg(r.true_heading_rad), 34.64470099, kHeadingTol_deg);
  EXPECT_NEAR(r.true_heading_rad, 0.604664, 0.5e-6);
  EXPECT_NEAR(rad_to_deg(r.heading_error_rad), 4.644700992, kErrorTol_deg);
  EXPECT_NEAR(r.heading_error_rad, 0.081065, 0.5e-6);
  EXPECT_TRUE(r.heading_defined);
}

}  // namespace
}  // namespace maghead
