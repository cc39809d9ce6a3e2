// The compass deviation curve fit and the sweeps.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "maghead/budget.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"

namespace maghead {
namespace {

// Least squares on an exact curve: the coefficients come back to rounding (condition number of the design ~1.5).
constexpr double kFitTol_rad = 1e-14;

TEST(BudgetDeviationCurve, RecoversKnownCoefficientsFromASyntheticCurve) {
  const double A = 0.01, B = -0.02, C = 0.035, D = 0.004, E = -0.0075;
  std::vector<double> psi, delta;
  for (int d = 0; d < 360; d += 15) {
    const double p = deg_to_rad(d);
    psi.push_back(p);
    delta.push_back(A + B * std::sin(p) + C * std::cos(p) + D * std::sin(2 * p) + E * std::cos(2 * p));
  }
  const DeviationCurve c = fit_deviation_curve(psi, delta);
  EXPECT_NEAR(c.A_rad, A, kFitTol_rad);
  EXPECT_NEAR(c.B_rad, B, kFitTol_rad);
  EXPECT_NEAR(c.C_rad, C, kFitTol_rad);
  EXPECT_NEAR(c.D_rad, D, kFitTol_rad);
  EXPECT_NEAR(c.E_rad, E, kFitTol_rad);
  EXPECT_NEAR(c.rms_residual_rad, 0.0, kFitTol_rad);
}

TEST(BudgetDeviationCurve, HarmonicOutsideTheModelIsLeftInTheResidual) {
  // A sin 3psi term is orthogonal to the five terms on equally spaced headings: the fit ignores it and the RMS
  // residual is its RMS, amplitude / sqrt(2).
  std::vector<double> psi, delta;
  for (int d = 0; d < 360; d += 10) {
    const double p = deg_to_rad(d);
    psi.push_back(p);
    delta.push_back(0.02 + 0.003 * std::sin(3 * p));
  }
  const DeviationCurve c = fit_deviation_curve(psi, delta);
  EXPECT_NEAR(c.A_rad, 0.02, kFitTol_rad);
  EXPECT_NEAR(c.B_rad, 0.0, kFitTol_rad);
  EXPECT_NEAR(c.rms_residual_rad, 0.003 / std::sqrt(2.0), kFitTol_rad);
}

TEST(BudgetDeviationCurve, TooFewOrDegeneratePointsThrow) {
  const std::vector<double> four = {0.0, 1.0, 2.0, 3.0};
  EXPECT_THROW(fit_deviation_curve(four, four), InputError);
  const std::vector<double> same(8, 0.3);
  EXPECT_THROW(fit_deviation_curve(same, same), InputError);
}

TEST(BudgetSweep, YawSweepOfHardIronIsTheClassicSemicircularDeviation) {
  // Level body, declination 0, hard iron b only. With C_b_n a pure yaw rotation, m_b = (H cos psi + b_x,
  // -H sin psi + b_y, Z), and eq. (6.6) with phi = theta = 0 gives psi_m = atan2(H sin psi - b_y, H cos psi + b_x).
  // To first order in b/H: delta = -(b_x / H) sin psi - (b_y / H) cos psi, the semicircular deviation (B, C).
  const double b_x = 0.8, b_y = -0.6;
  BudgetInput in;
  in.scenario = without_errors(Scenario::example_6_1());
  in.scenario.attitude = {0.0, 0.0, 0.0};
  in.scenario.declination_rad = 0.0;
  in.scenario.hard_iron_b_uT = Vec3(b_x, b_y, 0.0);
  const double H = in.scenario.field_magnitude_uT * std::cos(in.scenario.dip_rad);
  const std::vector<SweepPoint> pts = run_sweep(in, SweepVariable::yaw, "test");
  ASSERT_EQ(pts.size(), 72u);
  std::vector<double> psi, delta;
  for (const SweepPoint& p : pts) {
    ASSERT_TRUE(p.defined);
    const double exact = std::remainder(
        std::atan2(H * std::sin(p.value_rad) - b_y, H * std::cos(p.value_rad) + b_x) - p.value_rad, 2 * kPi);
    EXPECT_NEAR(p.error_rad, exact, 1e-13);
    EXPECT_EQ(p.sigma_rad, 0.0);  // no sigma block
    psi.push_back(p.value_rad);
    delta.push_back(p.error_rad);
  }
  // The first-order terms; the third-order terms of the expansion, (b/H)^3 ~ 2e-5 rad, also fall on sin/cos psi.
  constexpr double kThirdOrderTol_rad = 1e-4;
  const DeviationCurve c = fit_deviation_curve(psi, delta);
  EXPECT_NEAR(c.B_rad, -b_x / H, kThirdOrderTol_rad);
  EXPECT_NEAR(c.C_rad, -b_y / H, kThirdOrderTol_rad);
}

TEST(BudgetSweep, DipSweepAndLinearisedSigma) {
  BudgetInput in;
  in.scenario = Scenario::example_6_1();
  in.sigma = BudgetSigma{};
  in.sigma->declination_rad = deg_to_rad(0.5);
  const std::vector<SweepPoint> pts = run_sweep(in, SweepVariable::dip, "test");
  ASSERT_EQ(pts.size(), 35u);
  EXPECT_NEAR(rad_to_deg(pts.front().value_rad), -85.0, 1e-12);
  EXPECT_NEAR(rad_to_deg(pts.back().value_rad), 85.0, 1e-12);
  for (const SweepPoint& p : pts) {
    ASSERT_TRUE(p.defined);
    Scenario s = in.scenario;
    s.dip_rad = p.value_rad;
    EXPECT_EQ(p.error_rad, run_scenario(s).heading_error_rad);
    EXPECT_NEAR(p.sigma_rad, deg_to_rad(0.5), 1e-15);  // the declination error passes through 1:1
  }
}

TEST(BudgetSweep, LatitudeNeedsAModel) {
  BudgetInput in;
  in.scenario = Scenario::example_6_1();
  EXPECT_THROW(run_sweep(in, SweepVariable::latitude, "test"), InputError);
}

}  // namespace
}  // namespace maghead
