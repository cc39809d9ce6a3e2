// Parameter uncertainty, the consistency check, the level-swing (horizontal) model and the default model choice,
// against simulated recordings of known truth and analytic identities.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <vector>

#include "level_swing.hpp"
#include "maghead/calibration.hpp"
#include "maghead/conventions.hpp"
#include "maghead/field.hpp"
#include "maghead/heading.hpp"
#include "simulate.hpp"

namespace maghead::test {
namespace {

const Vec3 kField_n = field_ned(48.0, deg_to_rad(3.0), deg_to_rad(65.0));  // uT
Mat3 soft_iron_M() {
  Mat3 M;
  M << 0.03, -0.01, 0.0, -0.01, -0.02, 0.01, 0.0, 0.01, 0.04;
  return M;
}

// Issue 16 target: a well-covered ellipsoid stays ok and its sigmas cover the truth. 200 recordings of N = 300
// uniform attitudes, 0.2 uT noise, F given. Per recording all three hard-iron axes within 4 sigma; the mean
// reported sigma within 30 % of the empirical spread of the errors over the recordings, per axis.
TEST(CalibrationUncertainty, EllipsoidSigmasCoverTheTruthOver200Recordings) {
  constexpr int kRecordings = 200;
  constexpr std::size_t kSamples = 300;
  constexpr double kNoise_uT = 0.2;
  constexpr double kCoverSigmas = 4.0;
  constexpr double kMinCoveredFraction = 0.95;
  constexpr double kSigmaSpreadTol = 0.30;
  const Vec3 b(-4.0, 9.0, 2.5);
  CalibrationOptions o;
  o.model = CalibrationModel::ellipsoid;
  o.field_magnitude = kField_n.norm();
  int covered = 0, ok = 0;
  Vec3 sum_sigma = Vec3::Zero(), sum_err = Vec3::Zero(), sum_err2 = Vec3::Zero();
  Mat3 sum_sW = Mat3::Zero(), sum_eW2 = Mat3::Zero();
  for (int k = 0; k < kRecordings; ++k) {
    const Recording rec = simulate_uniform(kSamples, kField_n, b, soft_iron_M(), kNoise_uT, 1000U + k);
    const CalibrationResult r = calibrate_magnetometer(rec.m_m_b, o);
    ok += r.status == CalibrationStatus::ok ? 1 : 0;
    const Vec3 e = r.calibration.hard_iron_s - b;
    covered += (e.array().abs() <= kCoverSigmas * r.hard_iron_sigma.array()).all() ? 1 : 0;
    sum_sigma += r.hard_iron_sigma;
    sum_err += e;
    sum_err2 += e.cwiseProduct(e);
    // The fit returns the symmetric polar factor of W; the simulated M is symmetric, so W = I + M is the truth.
    const Mat3 eW = r.calibration.W - (Mat3::Identity() + soft_iron_M());
    sum_sW += r.soft_iron_sigma;
    sum_eW2 += eW.cwiseProduct(eW);
  }
  EXPECT_EQ(ok, kRecordings);
  EXPECT_GE(covered, kMinCoveredFraction * kRecordings);
  std::cout << covered << " of " << kRecordings << " recordings have all three errors within 4 sigma\n";
  for (int a = 0; a < 3; ++a) {
    const double mean = sum_err(a) / kRecordings;
    const double spread = std::sqrt(sum_err2(a) / kRecordings - mean * mean);
    const double sigma = sum_sigma(a) / kRecordings;
    EXPECT_NEAR(sigma / spread, 1.0, kSigmaSpreadTol) << "axis " << a << ": sigma " << sigma << ", spread " << spread;
    std::cout << "hard iron axis " << a << ": mean sigma " << sigma << " uT, spread of the errors " << spread
              << " uT\n";
  }
  for (int i = 0; i < 3; ++i) {
    const double sigma = sum_sW(i, i) / kRecordings, rms = std::sqrt(sum_eW2(i, i) / kRecordings);
    EXPECT_NEAR(sigma / rms, 1.0, kSigmaSpreadTol) << "W(" << i << "," << i << ")";
  }
}

// Residuals correlated in time inflate the sigma: the same recording with the noise replaced by a slow drift
// (a random walk with the same per-sample spread) must report a larger hard-iron sigma than with white noise.
TEST(CalibrationUncertainty, CorrelatedResidualsInflateTheSigma) {
  const Vec3 b(1.0, -2.0, 3.0);
  const Recording clean = simulate_uniform(2000, kField_n, b, Mat3::Zero(), 0.0, 5);
  std::mt19937_64 rng(6);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Vec3> white = clean.m_m_b, slow = clean.m_m_b;
  Vec3 walk = Vec3::Zero();
  constexpr double kSigma_uT = 0.2;
  for (std::size_t i = 0; i < white.size(); ++i) {
    white[i] += kSigma_uT * Vec3(g(rng), g(rng), g(rng));
    // AR(1) with a correlation time of ~100 samples and the same stationary spread.
    constexpr double kRho = 0.99;
    walk = kRho * walk + std::sqrt(1.0 - kRho * kRho) * kSigma_uT * Vec3(g(rng), g(rng), g(rng));
    slow[i] += walk;
  }
  CalibrationOptions o;
  o.model = CalibrationModel::sphere;
  o.field_magnitude = kField_n.norm();
  o.loss = RobustLoss::squared;
  const CalibrationResult rw = calibrate_magnetometer(white, o), rs = calibrate_magnetometer(slow, o);
  ASSERT_NE(rw.status, CalibrationStatus::refused);
  ASSERT_NE(rs.status, CalibrationStatus::refused);
  // Samples ~100 apart are correlated: the effective sample count is ~N (1 - rho) / (1 + rho) = N / 200, so the
  // sigma should grow by several times (at least 3, a conservative bound for blocks of 2000 / 64 = 31 samples).
  EXPECT_GT(rs.hard_iron_sigma.norm(), 3.0 * rw.hard_iron_sigma.norm());
}

TEST(CalibrationUncertainty, HeadingErrorIncludesTheParameterPart) {
  const Recording rec = simulate_uniform(300, kField_n, Vec3(1, 2, 3), soft_iron_M(), 0.2, 9);
  CalibrationOptions o;
  o.field_magnitude = kField_n.norm();
  o.horizontal_field = std::hypot(kField_n.x(), kField_n.y());
  const CalibrationResult r = calibrate_magnetometer(rec.m_m_b, o);
  ASSERT_EQ(r.status, CalibrationStatus::ok) << r.message;
  EXPECT_GT(r.heading_error_parameters_deg, 0.0);
  // Independent parts add in quadrature (tangents: atan is nearly linear at these sizes).
  constexpr double kQuadratureTol_deg = 1e-3;
  EXPECT_NEAR(std::tan(deg_to_rad(r.heading_error_deg)),
              std::hypot(std::tan(deg_to_rad(r.heading_error_residual_deg)),
                         std::tan(deg_to_rad(r.heading_error_parameters_deg))),
              deg_to_rad(kQuadratureTol_deg));
}

TEST(CalibrationUncertainty, HardIronSigmaALargeFractionOfHIsPoor) {
  // Well-spread directions (the geometry is fine: condition number near 1) but 10 uT of noise on 100 samples: the
  // hard-iron sigma is about 10 sqrt(3 / 100) = 1.7 uT per axis, far above 5 % of H = 20 uT.
  const std::vector<Vec3> m = simulate_uniform(100, Vec3(50.0, 0.0, 0.0), Vec3(1, 2, 3), Mat3::Zero(), 10.0, 3).m_m_b;
  const double F = 50.0;
  CalibrationOptions o;
  o.model = CalibrationModel::sphere;
  o.field_magnitude = F;
  o.horizontal_field = 20.0;
  const CalibrationResult r = calibrate_magnetometer(m, o);
  ASSERT_NE(r.status, CalibrationStatus::refused) << r.message;
  EXPECT_GT(r.hard_iron_sigma.norm(), kMaxHardIronSigmaFractionOfH * 20.0);
  EXPECT_EQ(r.status, CalibrationStatus::poor);
  EXPECT_NE(r.message.find("poorly determined"), std::string::npos) << r.message;
}

// Consistency check: on a recording with hard iron, the true calibration reduces the dip spread per heading sector
// (ideally to the noise), and a calibration with a wrong hard iron applied to already clean data makes it worse.
TEST(ConsistencyCheck, TrueCalibrationHelpsAndAWrongOneIsWorse) {
  const Vec3 b(6.0, -4.0, 3.0);
  const Recording rec = simulate_uniform(3000, kField_n, b, Mat3::Zero(), 0.1, 21);
  std::vector<Vec3> down(rec.C_b_n.size());
  for (std::size_t i = 0; i < down.size(); ++i) down[i] = rec.C_b_n[i].col(2);
  MagCalibration truth;
  truth.hard_iron_s = b;
  const auto good = consistency_check(rec.m_m_b, down, truth);
  ASSERT_TRUE(good.has_value());
  EXPECT_FALSE(good->dip_worse);
  EXPECT_FALSE(good->norm_worse);
  // Noise 0.1 uT on a 48 uT field: dip noise 0.1 / 48 rad = 0.12 deg; allow 3x for the sector weighting.
  constexpr double kDipNoise_deg = 3.0 * 0.12;
  EXPECT_LT(good->dip_spread_after_deg, kDipNoise_deg);
  EXPECT_GT(good->dip_spread_before_deg, 5.0 * kDipNoise_deg);

  std::vector<Vec3> clean(rec.m_m_b.size());
  for (std::size_t i = 0; i < clean.size(); ++i) clean[i] = rec.m_m_b[i] - b;
  const auto bad = consistency_check(clean, down, truth);  // subtracts b from data that have none
  ASSERT_TRUE(bad.has_value());
  EXPECT_TRUE(bad->dip_worse);
  EXPECT_TRUE(bad->norm_worse);
}

// Level swing, library: roll and pitch within 2 deg, hard iron of several uT, 0.1 uT noise.
TEST(HorizontalCalibration, LevelSwingRecoversTheHorizontalHardIron) {
  const Vec3 b(5.0, -7.0, 4.0);
  const LevelSwing s = simulate_level_swing(3000, kField_n, b, Mat3::Zero(), 0.1, deg_to_rad(2.0), 31);
  std::vector<Vec3> down(s.f_b.size());
  for (std::size_t i = 0; i < down.size(); ++i) down[i] = -s.f_b[i];
  CalibrationInput in;
  in.m_m_b = s.m_m_b;
  in.down_b = down;
  const CalibrationResult r = calibrate(in, CalibrationOptions{}, true);
  ASSERT_EQ(r.model, CalibrationModel::horizontal) << r.model_choice;
  ASSERT_EQ(r.status, CalibrationStatus::ok) << r.message;
  constexpr double kHardIronTol_uT = 0.1;  // the target
  EXPECT_NEAR(r.calibration.hard_iron_s.x(), b.x(), kHardIronTol_uT);
  EXPECT_NEAR(r.calibration.hard_iron_s.y(), b.y(), kHardIronTol_uT);
  // Kept 0 along the mean vertical, which is the body's z within the mean tilt (~0.1 deg here).
  constexpr double kVerticalTol_uT = 0.02;
  EXPECT_NEAR(r.calibration.hard_iron_s.z(), 0.0, kVerticalTol_uT);
  EXPECT_FALSE(r.vertical_hard_iron_observable);
  EXPECT_NEAR(r.hard_iron_sigma.z(), 0.0, kVerticalTol_uT);
  EXPECT_LT(r.hard_iron_sigma.x(), kHardIronTol_uT);
  // |error| within 4 sigma (sigma from the time-block sandwich).
  EXPECT_LE(std::abs(r.calibration.hard_iron_s.x() - b.x()), 4.0 * r.hard_iron_sigma.x() + 0.02);
  ASSERT_TRUE(r.consistency.has_value());
  EXPECT_LT(r.consistency->dip_spread_after_deg, r.consistency->dip_spread_before_deg);
  // Deviation before, against the calibrated heading: a hard iron of horizontal size r H gives the first
  // harmonic of amplitude exactly r (atan(r sin x / (1 + r cos x)) = sum (-1)^(n+1) r^n sin(nx) / n).
  ASSERT_TRUE(r.deviation_before.has_value());
  const double H = std::hypot(kField_n.x(), kField_n.y());
  const double amplitude = std::hypot(r.deviation_before->B_rad, r.deviation_before->C_rad);
  constexpr double kAmplitudeTol_rad = 0.01;  // noise, tilt and the fit's own hard-iron error (< 0.1 / 20)
  EXPECT_NEAR(amplitude, std::hypot(b.x(), b.y()) / H, kAmplitudeTol_rad);
  // The heading with that calibration (eq. 6.6, accelerometer levelling) is within 0.5 deg rms of the truth.
  double sum2 = 0.0;
  for (std::size_t i = 0; i < s.m_m_b.size(); ++i) {
    const Vec3 mc = r.calibration.correction() * (s.m_m_b[i] - r.calibration.hard_iron_s);
    const RollPitch lv = level_from_specific_force(s.f_b[i]);
    const double psi = magnetic_heading(mc, lv.roll_rad, lv.pitch_rad).heading_rad;
    const double e = std::remainder(psi - (s.yaw_rad[i] - std::atan2(kField_n.y(), kField_n.x())), kTwoPi);
    sum2 += e * e;
  }
  constexpr double kHeadingRmsTol_deg = 0.5;  // the target
  EXPECT_LT(rad_to_deg(std::sqrt(sum2 / static_cast<double>(s.m_m_b.size()))), kHeadingRmsTol_deg);
}

TEST(HorizontalCalibration, HorizontalSoftIronIsRecoveredAndTheDeviationVanishesAgainstTheYaw) {
  const Vec3 b(3.0, 2.0, -5.0);
  Mat3 M = Mat3::Zero();
  M(0, 0) = 0.05, M(1, 1) = -0.03, M(0, 1) = M(1, 0) = 0.02;
  const LevelSwing s = simulate_level_swing(4000, kField_n, b, M, 0.1, deg_to_rad(2.0), 41);
  std::vector<Vec3> down(s.f_b.size());
  for (std::size_t i = 0; i < down.size(); ++i) down[i] = -s.f_b[i];
  CalibrationOptions o;
  o.model = CalibrationModel::horizontal;
  const CalibrationResult r = calibrate_horizontal(s.m_m_b, down, o, s.C_b_n, kField_n);
  ASSERT_EQ(r.status, CalibrationStatus::ok) << r.message;
  // With H from m_n the 2x2 W is absolute: compare with I + M's horizontal block.
  constexpr double kSoftIronTol = 0.005;  // 0.1 uT noise on 20 uT over 4000 samples, and the tilt coupling
  EXPECT_NEAR(r.calibration.W(0, 0), 1.05, kSoftIronTol);
  EXPECT_NEAR(r.calibration.W(1, 1), 0.97, kSoftIronTol);
  EXPECT_NEAR(r.calibration.W(0, 1), 0.02, kSoftIronTol);
  EXPECT_NEAR(r.calibration.W(2, 2), 1.0, 1e-4);  // I's along the mean vertical
  ASSERT_TRUE(r.deviation_against_truth);
  ASSERT_TRUE(r.deviation_before && r.deviation_after);
  constexpr double kResidualDeviation_deg = 0.1;
  for (const double c :
       {r.deviation_after->B_rad, r.deviation_after->C_rad, r.deviation_after->D_rad, r.deviation_after->E_rad})
    EXPECT_LT(std::abs(rad_to_deg(c)), kResidualDeviation_deg);
  EXPECT_GT(std::abs(rad_to_deg(r.deviation_before->B_rad)), 5.0);
}

TEST(HorizontalCalibration, RefusesATiltedRecording) {
  const LevelSwing s = simulate_level_swing(1000, kField_n, Vec3(1, 1, 1), Mat3::Zero(), 0.1, deg_to_rad(40.0), 5);
  std::vector<Vec3> down(s.f_b.size());
  for (std::size_t i = 0; i < down.size(); ++i) down[i] = -s.f_b[i];
  const CalibrationResult r = calibrate_horizontal(s.m_m_b, down, CalibrationOptions{});
  EXPECT_EQ(r.status, CalibrationStatus::refused);
  EXPECT_EQ(r.reason, RefusalReason::not_level) << r.message;
}

TEST(ModelChoice, FromTheInput) {
  const Recording rec = simulate_uniform(500, kField_n, Vec3(1, 2, 3), soft_iron_M(), 0.1, 2);
  CalibrationInput in;
  in.m_m_b = rec.m_m_b;
  EXPECT_EQ(choose_calibration_model(in).model, CalibrationModel::ellipsoid);
  in.C_b_n = rec.C_b_n;
  EXPECT_EQ(choose_calibration_model(in).model, CalibrationModel::ellipsoid);  // attitudes without the field
  in.m_n = kField_n;
  const ModelChoice c = choose_calibration_model(in);
  EXPECT_EQ(c.model, CalibrationModel::attitude_aided);
  EXPECT_NE(c.reason.find("attitude"), std::string::npos);

  const LevelSwing s = simulate_level_swing(1000, kField_n, Vec3(4, -3, 2), Mat3::Zero(), 0.1, deg_to_rad(2.0), 8);
  CalibrationInput sw;
  sw.m_m_b = s.m_m_b;
  sw.C_b_n = s.C_b_n;
  sw.m_n = kField_n;  // attitudes and field, but a level swing: the vertical parameters are not determined
  EXPECT_EQ(choose_calibration_model(sw).model, CalibrationModel::horizontal);
  std::vector<Vec3> down;
  for (const Mat3& C : s.C_b_n) down.push_back(C.col(2));
  const LevelSwingTest t = level_swing_test(s.m_m_b, down);
  EXPECT_TRUE(t.level_swing);
  EXPECT_LT(t.tilt_p95_deg, 2.0 * std::sqrt(2.0));  // roll and pitch each within 2 deg
}

}  // namespace
}  // namespace maghead::test
