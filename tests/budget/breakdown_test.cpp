// The deterministic breakdown of Groves Example 6.1 against the chain re-derived here from the seed's equations
// (../shared/seed/example-6.1-magnetic-heading.txt: eq. 2.22, 6.1, 6.9, 6.6, 6.7) with plain arrays, independent of
// the library's chain.
#include <gtest/gtest.h>

#include <cmath>

#include "maghead/budget.hpp"
#include "maghead/conventions.hpp"

namespace maghead {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// The seed's inputs, re-typed from its INPUTS block. Errors are scaled by one switch per source.
struct SeedErrors {
  double roll = 0.1, pitch = -0.15, declination = 0.3;  // deg
  double anomaly[3] = {2.0, -1.8, 3.0};                 // uT, NED
  double hard[3] = {-1.0, -0.5, 1.0};                   // uT, body
  double soft[3][3] = {{0.012, -0.014, 0.006}, {-0.008, 0.007, 0.017}, {0.003, -0.019, -0.011}};
};

// Which sources are on, in the order roll, pitch, declination, anomaly, hard iron, soft iron.
struct On {
  bool roll, pitch, declination, anomaly, hard, soft;
};

// Heading error (deg) of the seed's chain with the chosen sources switched on.
double seed_heading_error_deg(On on) {
  const SeedErrors e;
  const double phi = 4.0 * kDeg, th = -6.0 * kDeg, psi = 30.0 * kDeg;
  // (2.22)
  const double C[3][3] = {
      {std::cos(th) * std::cos(psi), std::cos(th) * std::sin(psi), -std::sin(th)},
      {-std::cos(phi) * std::sin(psi) + std::sin(phi) * std::sin(th) * std::cos(psi),
       std::cos(phi) * std::cos(psi) + std::sin(phi) * std::sin(th) * std::sin(psi), std::sin(phi) * std::cos(th)},
      {std::sin(phi) * std::sin(psi) + std::cos(phi) * std::sin(th) * std::cos(psi),
       -std::sin(phi) * std::cos(psi) + std::cos(phi) * std::sin(th) * std::sin(psi), std::cos(phi) * std::cos(th)}};
  // (6.1)
  const double B = 45.0, alpha = 10.0 * kDeg, gamma = 40.0 * kDeg;
  double mn[3] = {std::cos(alpha) * std::cos(gamma) * B, std::sin(alpha) * std::cos(gamma) * B, std::sin(gamma) * B};
  for (int i = 0; i < 3; ++i) mn[i] += on.anomaly ? e.anomaly[i] : 0.0;
  // (6.9)
  double mb[3], mm[3];
  for (int i = 0; i < 3; ++i) mb[i] = C[i][0] * mn[0] + C[i][1] * mn[1] + C[i][2] * mn[2];
  for (int i = 0; i < 3; ++i) {
    mm[i] = mb[i] + (on.hard ? e.hard[i] : 0.0);
    for (int k = 0; k < 3; ++k) mm[i] += (on.soft ? e.soft[i][k] : 0.0) * mb[k];
  }
  // (6.6) with the measured roll and pitch
  const double ph = phi + (on.roll ? e.roll * kDeg : 0.0), tm = th + (on.pitch ? e.pitch * kDeg : 0.0);
  const double y = -mm[1] * std::cos(ph) + mm[2] * std::sin(ph);
  const double x = mm[0] * std::cos(tm) + mm[1] * std::sin(ph) * std::sin(tm) + mm[2] * std::cos(ph) * std::sin(tm);
  const double psi_m = std::atan2(y, x);
  // (6.7)
  const double psi_true = psi_m + alpha + (on.declination ? e.declination * kDeg : 0.0);
  return std::remainder(psi_true - psi, 2.0 * 3.14159265358979323846) / kDeg;
}

// Each source alone, in ErrorSource order.
constexpr On kAlone[kBiasSourceCount] = {
    {true, false, false, false, false, false}, {false, true, false, false, false, false},
    {false, false, true, false, false, false}, {false, false, false, true, false, false},
    {false, false, false, false, true, false}, {false, false, false, false, false, true}};
constexpr On kAll = {true, true, true, true, true, true};

// The seed prints the total to 9 decimals; the re-derivation and the library differ by rounding only (about
// 1e-14 deg for an error of 5 deg), so 1e-11 deg leaves a wide margin without hiding a real difference.
constexpr double kSeedTol_deg = 0.5e-9;
constexpr double kRederivedTol_deg = 1e-11;

TEST(BudgetBreakdown, Example61TotalMatchesTheSeed) {
  const Breakdown b = error_breakdown(Scenario::example_6_1());
  ASSERT_TRUE(b.defined);
  EXPECT_NEAR(rad_to_deg(b.total_rad), 4.644700992, kSeedTol_deg);
  EXPECT_NEAR(seed_heading_error_deg(kAll), 4.644700992, kSeedTol_deg);
}

TEST(BudgetBreakdown, Example61EachSourceAloneMatchesTheRederivation) {
  const Breakdown b = error_breakdown(Scenario::example_6_1());
  for (std::size_t k = 0; k < kBiasSourceCount; ++k) {
    EXPECT_NEAR(rad_to_deg(b.contribution_rad[k]), seed_heading_error_deg(kAlone[k]), kRederivedTol_deg)
        << error_source_name(error_source(k));
  }
  // The declination error enters eq. (6.7) additively: alone, it is exactly its own size.
  EXPECT_NEAR(rad_to_deg(b.contribution_rad[2]), 0.3, kRederivedTol_deg);
}

TEST(BudgetBreakdown, ContributionsPlusInteractionEqualTheTotal) {
  const Breakdown b = error_breakdown(Scenario::example_6_1());
  double sum = b.interaction_rad;
  for (const double c : b.contribution_rad) sum += c;
  // One rounding per addition of seven numbers below 0.1 rad.
  EXPECT_NEAR(sum, b.total_rad, 1e-15);
  // The interaction is the re-derived total minus the re-derived one-at-a-time errors.
  double rederived_sum = 0.0;
  for (const On& o : kAlone) rederived_sum += seed_heading_error_deg(o);
  EXPECT_NEAR(rad_to_deg(b.interaction_rad), seed_heading_error_deg(kAll) - rederived_sum, kRederivedTol_deg);
}

TEST(BudgetBreakdown, ErrorFreeScenarioHasNoError) {
  const Breakdown b = error_breakdown(without_errors(Scenario::example_6_1()));
  ASSERT_TRUE(b.defined);
  EXPECT_NEAR(b.total_rad, 0.0, 1e-15);
  for (const double c : b.contribution_rad) EXPECT_NEAR(c, 0.0, 1e-15);
}

TEST(BudgetBreakdown, WithOnlySourceKeepsOneSource) {
  const Scenario s = Scenario::example_6_1();
  const Scenario h = with_only_source(s, ErrorSource::hard_iron);
  EXPECT_EQ(h.hard_iron_b_uT, s.hard_iron_b_uT);
  EXPECT_EQ(h.anomaly_n_uT, Vec3::Zero());
  EXPECT_EQ(h.soft_iron_M, Mat3::Zero());
  EXPECT_EQ(h.roll_error_rad, 0.0);
  EXPECT_EQ(h.declination_error_rad, 0.0);
  EXPECT_EQ(h.attitude.yaw_rad, s.attitude.yaw_rad);
}

TEST(BudgetBreakdown, UndefinedHeadingIsReported) {
  Scenario s = Scenario::example_6_1();
  s.attitude = {0.0, 0.0, 0.0};
  s.dip_rad = kPi / 2.0;  // vertical field, no horizontal component without the errors
  s.anomaly_n_uT.setZero();
  const Breakdown b = error_breakdown(s);
  EXPECT_FALSE(b.defined);
  ASSERT_NE(b.undefined_reason, nullptr);
}

}  // namespace
}  // namespace maghead
