// Analytic sensitivities against central finite differences of the library's chain (run_scenario), and the
// linearised standard deviation against its definition.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "maghead/budget.hpp"
#include "maghead/conventions.hpp"

namespace maghead {
namespace {

// Perturbs parameter i of s by h (library units: rad, uT, 1), in the order of error_parameters().
void perturb(Scenario& s, std::size_t i, double h) {
  if (i == 0)
    s.roll_error_rad += h;
  else if (i == 1)
    s.pitch_error_rad += h;
  else if (i == 2)
    s.declination_error_rad += h;
  else if (i < 6)
    s.anomaly_n_uT(static_cast<int>(i - 3)) += h;
  else if (i < 9)
    s.hard_iron_b_uT(static_cast<int>(i - 6)) += h;
  else
    s.soft_iron_M(static_cast<int>((i - 9) / 3), static_cast<int>((i - 9) % 3)) += h;
}

double central_difference(const Scenario& s, std::size_t i, double h) {
  Scenario p = s, m = s;
  perturb(p, i, h);
  perturb(m, i, -h);
  return (run_scenario(p).heading_error_rad - run_scenario(m).heading_error_rad) / (2.0 * h);
}

// Steps: the truncation error of a central difference is h^2 f'''/6 and the rounding error about
// 1e-16 |psi| / h. With h = 1e-5 rad (angles), 1e-4 uT (fields of ~45 uT) and 1e-6 (M_m) both stay below 1e-9 of
// the smallest sensitivity tested, well inside the 1e-6 relative requirement of issue 6.
double step_of(std::size_t i) { return i < 3 ? 1e-5 : (i < 9 ? 1e-4 : 1e-6); }
constexpr double kRelTol = 1e-6;
// Floor for derivatives that are zero by symmetry (rad per unit): far below any physical sensitivity.
constexpr double kAbsFloor = 1e-12;

void expect_matches_finite_differences(const Scenario& s) {
  const Sensitivities J = heading_sensitivities(s);
  ASSERT_TRUE(J.defined);
  for (std::size_t i = 0; i < kErrorParameterCount; ++i) {
    const double fd = central_difference(s, i, step_of(i));
    EXPECT_NEAR(J.rad_per_unit[i], fd, kRelTol * std::abs(fd) + kAbsFloor) << error_parameters()[i].key;
  }
  // The measurement gradient is the hard-iron gradient (b_m adds to m_m^b).
  for (int k = 0; k < 3; ++k) EXPECT_EQ(J.rad_per_uT_measurement(k), J.rad_per_unit[6 + static_cast<std::size_t>(k)]);
}

TEST(BudgetSensitivity, Example61MatchesFiniteDifferences) {
  expect_matches_finite_differences(Scenario::example_6_1());
}

TEST(BudgetSensitivity, OtherAttitudesMatchFiniteDifferences) {
  for (const double yaw_deg : {0.0, 95.0, 181.0, 300.0}) {
    for (const double roll_deg : {-25.0, 0.0, 40.0}) {
      Scenario s = Scenario::example_6_1();
      s.attitude = {deg_to_rad(roll_deg), deg_to_rad(15.0), deg_to_rad(yaw_deg)};
      s.dip_rad = deg_to_rad(65.0);
      SCOPED_TRACE(testing::Message() << "yaw " << yaw_deg << " roll " << roll_deg);
      expect_matches_finite_differences(s);
    }
  }
}

TEST(BudgetSensitivity, UnitsAtTheEdge) {
  const Sensitivities J = heading_sensitivities(Scenario::example_6_1());
  // Angles: rad/rad is deg/deg. Fields and M_m: rad per unit times 180/pi.
  EXPECT_EQ(sensitivity_deg_per_unit(J, 0), J.rad_per_unit[0]);
  EXPECT_EQ(sensitivity_deg_per_unit(J, 2), 1.0);
  EXPECT_DOUBLE_EQ(sensitivity_deg_per_unit(J, 4), J.rad_per_unit[4] * 180.0 / kPi);
  EXPECT_DOUBLE_EQ(sensitivity_deg_per_unit(J, 17), J.rad_per_unit[17] * 180.0 / kPi);
  EXPECT_STREQ(error_parameters()[4].key, "anomaly_east_deg_per_uT");
  EXPECT_STREQ(error_parameters()[4].unit, "uT");
  EXPECT_STREQ(error_parameters()[10].key, "soft_iron_xy_deg_per_unit");
}

TEST(BudgetSensitivity, LinearisedStdIsTheRootSumOfSquares) {
  const Scenario s = Scenario::example_6_1();
  BudgetSigma sd;
  sd.roll_rad = deg_to_rad(0.1);
  sd.anomaly_uT = 1.0;
  sd.noise_uT = 0.2;
  const Sensitivities J = heading_sensitivities(s);
  const double var =
      std::pow(sd.roll_rad * J.rad_per_unit[0], 2) +
      sd.anomaly_uT * sd.anomaly_uT *
          (std::pow(J.rad_per_unit[3], 2) + std::pow(J.rad_per_unit[4], 2) + std::pow(J.rad_per_unit[5], 2)) +
      sd.noise_uT * sd.noise_uT * J.rad_per_uT_measurement.squaredNorm();
  const LinearisedStd lin = linearised_std(s, sd);
  EXPECT_NEAR(lin.total_rad, std::sqrt(var), 1e-15);
  // Per source: J at the source-alone point; a declination sigma passes through 1:1.
  sd.declination_rad = deg_to_rad(0.4);
  const LinearisedStd lin2 = linearised_std(s, sd);
  EXPECT_NEAR(lin2.per_source_rad[static_cast<std::size_t>(ErrorSource::declination_error)], deg_to_rad(0.4), 1e-15);
  EXPECT_EQ(lin2.per_source_rad[static_cast<std::size_t>(ErrorSource::hard_iron)], 0.0);
  const Sensitivities J_alone = heading_sensitivities(with_only_source(s, ErrorSource::roll_error));
  EXPECT_NEAR(lin2.per_source_rad[0], sd.roll_rad * std::abs(J_alone.rad_per_unit[0]), 1e-15);
}

TEST(BudgetSensitivity, UndefinedWhereTheHorizontalFieldVanishes) {
  Scenario s = without_errors(Scenario::example_6_1());
  s.attitude = {0.0, 0.0, 0.0};
  s.dip_rad = kPi / 2.0;
  EXPECT_FALSE(heading_sensitivities(s).defined);
}

}  // namespace
}  // namespace maghead
