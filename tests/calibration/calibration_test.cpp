// Calibration from simulated recordings with known truth (eq. 6.9 via magnetometer_measurement).
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <string>

#include "maghead/calibration.hpp"
#include "maghead/calibration_io.hpp"
#include "maghead/calibration_json.hpp"
#include "maghead/error.hpp"
#include "maghead/field.hpp"
#include "maghead/scenario.hpp"
#include "simulate.hpp"

namespace maghead {
namespace {

using test::simulate;
using test::simulate_uniform;

constexpr std::size_t kN = 4000;
// Relative tolerance on W demanded by the issue (dimensionless, Frobenius norm of the error over that of W).
constexpr double kSoftIronRelTol = 1e-3;
// Hard iron: the radial residuals inform b along each direction u_i, Fisher information N / (3 sigma^2) per axis
// for directions spread uniformly, so the estimate has a standard deviation sigma sqrt(3 / N) per axis; 5 of them.
double hard_iron_tol(double sigma, std::size_t n) { return 5.0 * sigma * std::sqrt(3.0 / static_cast<double>(n)); }
// Residual RMS versus the simulated noise: the RMS of N Gaussian samples has relative spread 1/sqrt(2N) (1.1 % at
// N = 4000), W^-1 changes the noise by up to |M| ~ 6 %, the 4-sigma outlier cut removes 0.1 %: 8 % in all.
constexpr double kResidualRelTol = 0.08;

// Example 6.1's field (m_E^n + m_A^n, uT) and a symmetric soft iron with hard iron of a typical board.
Vec3 example_field_n() {
  const Scenario s = Scenario::example_6_1();
  return field_ned(s.field_magnitude_uT, s.declination_rad, s.dip_rad) + s.anomaly_n_uT;
}
Mat3 symmetric_M() {
  Mat3 M;
  M << 0.05, 0.02, -0.01, 0.02, -0.03, 0.015, -0.01, 0.015, 0.02;
  return M;
}
const Vec3 kHardIron(12.0, -7.0, 25.0);

double rel_error(const Mat3& est, const Mat3& truth) { return (est - truth).norm() / truth.norm(); }

CalibrationOptions with_magnitude(CalibrationModel model, double F) {
  CalibrationOptions o;
  o.model = model;
  o.field_magnitude = F;
  return o;
}

void expect_ok(const CalibrationResult& r) {
  ASSERT_EQ(r.status, CalibrationStatus::ok) << r.message;
  EXPECT_EQ(r.reason, RefusalReason::none);
}

class EllipsoidNoise : public ::testing::TestWithParam<double> {};

TEST_P(EllipsoidNoise, RecoversHardIronSymmetricSoftIronAndNoise) {
  const double sigma = GetParam();
  const Vec3 m_n = example_field_n();
  const Mat3 M = symmetric_M();
  const auto rec = simulate_uniform(kN, m_n, kHardIron, M, sigma, 42);
  const CalibrationResult r =
      calibrate_magnetometer(rec.m_m_b, with_magnitude(CalibrationModel::ellipsoid, m_n.norm()));
  expect_ok(r);
  EXPECT_LT((r.calibration.hard_iron_s - kHardIron).cwiseAbs().maxCoeff(), hard_iron_tol(sigma, kN));
  EXPECT_LT(rel_error(r.calibration.W, Mat3::Identity() + M), kSoftIronRelTol);
  EXPECT_NEAR(r.residual_rms / sigma, 1.0, kResidualRelTol);
  EXPECT_NEAR(r.fit_error_percent, 100.0 * r.residual_rms / m_n.norm(), 1e-12);
  EXPECT_DOUBLE_EQ(r.field_magnitude, m_n.norm());
  EXPECT_TRUE(r.field_magnitude_given);
  EXPECT_FALSE(r.rotation_observable);
  EXPECT_GT(r.coverage, 0.95);  // 4000 uniform directions miss a 1 % cell with probability e^-40
  EXPECT_LT(r.condition_number, 10.0);
  EXPECT_EQ(r.samples_used + r.outliers, kN);
  // Heading error: the residual part is atan(residual / H) with H = F assumed; the total adds the parameters' part.
  EXPECT_NEAR(r.heading_error_residual_deg, rad_to_deg(std::atan(r.residual_rms / m_n.norm())), 1e-12);
  EXPECT_GT(r.heading_error_deg, r.heading_error_residual_deg);
}

INSTANTIATE_TEST_SUITE_P(NoiseLevels_uT, EllipsoidNoise, ::testing::Values(0.05, 0.2, 0.5));

TEST(Calibration, LongRecordingsKeepTheFullDataAccuracy) {
  // Above 8192 samples the fit converges on a 4096-sample subsample and polishes on all samples: the tolerance is
  // that of the full N, five times tighter than the subsample's.
  const double sigma = 0.2;
  const std::size_t n = 100000;
  const Vec3 m_n = example_field_n();
  const Scenario s = Scenario::example_6_1();
  auto rec = simulate_uniform(n, m_n, kHardIron, symmetric_M(), sigma, 17);
  for (std::size_t i = 0; i < n; i += 50) rec.m_m_b[i] += Vec3(20.0, -15.0, 10.0);
  const CalibrationResult r =
      calibrate_magnetometer(rec.m_m_b, with_magnitude(CalibrationModel::ellipsoid, m_n.norm()));
  expect_ok(r);
  EXPECT_LT((r.calibration.hard_iron_s - kHardIron).cwiseAbs().maxCoeff(), hard_iron_tol(sigma, n));
  EXPECT_LT(rel_error(r.calibration.W, Mat3::Identity() + symmetric_M()), kSoftIronRelTol);
  EXPECT_NEAR(r.residual_rms / sigma, 1.0, kResidualRelTol);

  auto aided = simulate_uniform(n, m_n, s.hard_iron_b_uT, s.soft_iron_M, sigma, 18);
  for (std::size_t i = 0; i < n; i += 50) aided.m_m_b[i] += Vec3(20.0, -15.0, 10.0);
  CalibrationOptions o;
  o.model = CalibrationModel::attitude_aided;
  const CalibrationResult a = calibrate_with_attitude(aided.m_m_b, aided.C_b_n, m_n, o);
  expect_ok(a);
  EXPECT_LT((a.calibration.hard_iron_s - s.hard_iron_b_uT).cwiseAbs().maxCoeff(), 5.0 * sigma / std::sqrt(n * 1.0));
  EXPECT_LT((a.calibration.W - (Mat3::Identity() + s.soft_iron_M)).cwiseAbs().maxCoeff(),
            5.0 * sigma / (m_n.norm() * std::sqrt(n / 3.0)));
}

TEST(Calibration, WithoutReferenceMagnitudeNormalisesDetW) {
  // With W_true = I + M, det(W / c) = 1 for c = cbrt(det W_true), and |(W / c)^-1 (m - b)| = c F.
  const Vec3 m_n = example_field_n();
  const Mat3 W_true = Mat3::Identity() + symmetric_M();
  const auto rec = simulate_uniform(kN, m_n, kHardIron, symmetric_M(), 0.1, 7);
  CalibrationOptions o;
  const CalibrationResult r = calibrate_magnetometer(rec.m_m_b, o);
  expect_ok(r);
  const double c = std::cbrt(W_true.determinant());
  EXPECT_NEAR(r.calibration.W.determinant(), 1.0, 1e-12);
  EXPECT_LT(rel_error(r.calibration.W, W_true / c), kSoftIronRelTol);
  EXPECT_NEAR(r.field_magnitude / (c * m_n.norm()), 1.0, kSoftIronRelTol);
  EXPECT_FALSE(r.field_magnitude_given);
  EXPECT_LT((r.calibration.hard_iron_s - kHardIron).cwiseAbs().maxCoeff(), hard_iron_tol(0.1, kN));
}

TEST(Calibration, NonSymmetricSoftIronGivesItsSymmetricPolarFactor) {
  // |W^-1 y| = |P^-1 y| for all y exactly when W W^T = P^2: magnitudes determine P = (W W^T)^(1/2), not W.
  const Scenario s = Scenario::example_6_1();
  const Vec3 m_n = example_field_n();
  const Mat3 W = Mat3::Identity() + s.soft_iron_M;
  const Eigen::SelfAdjointEigenSolver<Mat3> es(W * W.transpose());
  const Mat3 P = es.eigenvectors() * es.eigenvalues().cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
  const auto rec = simulate_uniform(kN, m_n, s.hard_iron_b_uT, s.soft_iron_M, 0.1, 11);
  const CalibrationResult r =
      calibrate_magnetometer(rec.m_m_b, with_magnitude(CalibrationModel::ellipsoid, m_n.norm()));
  expect_ok(r);
  EXPECT_LT(rel_error(r.calibration.W, P), kSoftIronRelTol);
  EXPECT_LT((r.calibration.W - r.calibration.W.transpose()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((r.calibration.hard_iron_s - s.hard_iron_b_uT).cwiseAbs().maxCoeff(), hard_iron_tol(0.1, kN));
}

TEST(Calibration, SphereRecoversHardIronWithIdentityW) {
  const Vec3 m_n = example_field_n();
  const auto rec = simulate_uniform(kN, m_n, kHardIron, Mat3::Zero(), 0.2, 3);
  CalibrationOptions o;
  o.model = CalibrationModel::sphere;
  const CalibrationResult r = calibrate_magnetometer(rec.m_m_b, o);
  expect_ok(r);
  EXPECT_LT((r.calibration.W - Mat3::Identity()).cwiseAbs().maxCoeff(), 1e-12);  // det W = 1 and W = s I
  EXPECT_LT((r.calibration.hard_iron_s - kHardIron).cwiseAbs().maxCoeff(), hard_iron_tol(0.2, kN));
  // The fitted radius: the geometric fit is unbiased to O(sigma^2 / F) = 1e-3 uT.
  EXPECT_NEAR(r.field_magnitude, m_n.norm(), 5.0 * 0.2 / std::sqrt(static_cast<double>(kN)) + 1e-3);
  EXPECT_NEAR(r.residual_rms / 0.2, 1.0, kResidualRelTol);
}

TEST(Calibration, DiagonalRecoversAxisScales) {
  const Vec3 m_n = example_field_n();
  const Mat3 M = Vec3(0.06, -0.04, 0.02).asDiagonal();
  const auto rec = simulate_uniform(kN, m_n, kHardIron, M, 0.2, 5);
  const CalibrationResult r = calibrate_magnetometer(rec.m_m_b, with_magnitude(CalibrationModel::diagonal, m_n.norm()));
  expect_ok(r);
  EXPECT_LT(rel_error(r.calibration.W, Mat3::Identity() + M), kSoftIronRelTol);
  EXPECT_EQ(r.calibration.W(0, 1), 0.0);
  EXPECT_LT((r.calibration.hard_iron_s - kHardIron).cwiseAbs().maxCoeff(), hard_iron_tol(0.2, kN));
}

TEST(Calibration, TwoPercentOutliersDoNotMoveTheEstimate) {
  const double sigma = 0.1;
  const Vec3 m_n = example_field_n();
  const Mat3 M = symmetric_M();
  auto rec = simulate_uniform(kN, m_n, kHardIron, M, sigma, 99);
  // Every 50th sample replaced by a spike: a random vector of 10 to 60 uT added (a disturbance, a bit error).
  std::mt19937_64 rng(1234);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> size(10.0, 60.0);
  std::size_t injected = 0;
  for (std::size_t i = 0; i < kN; i += 50, ++injected)
    rec.m_m_b[i] += Vec3(g(rng), g(rng), g(rng)).normalized() * size(rng);
  const CalibrationResult r =
      calibrate_magnetometer(rec.m_m_b, with_magnitude(CalibrationModel::ellipsoid, m_n.norm()));
  expect_ok(r);
  // The clean tolerances, with 98 % of the samples.
  EXPECT_LT((r.calibration.hard_iron_s - kHardIron).cwiseAbs().maxCoeff(), hard_iron_tol(sigma, kN - injected));
  EXPECT_LT(rel_error(r.calibration.W, Mat3::Identity() + M), kSoftIronRelTol);
  EXPECT_NEAR(r.residual_rms / sigma, 1.0, kResidualRelTol);
  // A spike along the sphere's tangent can stay within 4 sigma of the surface: most, not all, are flagged.
  EXPECT_GE(r.outliers, injected * 9 / 10);
  EXPECT_LE(r.outliers, injected + 5);
}

TEST(Calibration, AttitudeAidedRecoversFullExample61SoftIronAndHardIron) {
  const Scenario s = Scenario::example_6_1();
  const Vec3 m_n = example_field_n();
  const double sigma = 0.1;
  const std::size_t n = 3000;
  const auto rec = simulate_uniform(n, m_n, s.hard_iron_b_uT, s.soft_iron_M, sigma, 21);
  CalibrationOptions o;
  o.model = CalibrationModel::attitude_aided;
  const CalibrationResult r = calibrate_with_attitude(rec.m_m_b, rec.C_b_n, m_n, o);
  expect_ok(r);
  EXPECT_TRUE(r.rotation_observable);
  // Linear LS m = b + W v: per axis, var(W_ij) = sigma^2 / (N |m_n|^2 / 3) for uniform v, var(b_k) = sigma^2 / N.
  const double tol_W = 5.0 * sigma / (m_n.norm() * std::sqrt(n / 3.0));
  const double tol_b = 5.0 * sigma / std::sqrt(static_cast<double>(n));
  EXPECT_LT((r.calibration.W - (Mat3::Identity() + s.soft_iron_M)).cwiseAbs().maxCoeff(), tol_W);
  EXPECT_LT((r.calibration.hard_iron_s - s.hard_iron_b_uT).cwiseAbs().maxCoeff(), tol_b);
  EXPECT_NEAR(r.residual_rms / sigma, 1.0, kResidualRelTol);
  EXPECT_DOUBLE_EQ(r.field_magnitude, m_n.norm());
  EXPECT_NEAR(r.horizontal_field, std::hypot(m_n.x(), m_n.y()), 1e-12);
  EXPECT_TRUE(r.horizontal_field_given);
}

TEST(Calibration, AttitudeAidedIgnoresTwoPercentOutliers) {
  const Scenario s = Scenario::example_6_1();
  const Vec3 m_n = example_field_n();
  const std::size_t n = 3000;
  auto rec = simulate_uniform(n, m_n, s.hard_iron_b_uT, s.soft_iron_M, 0.1, 22);
  for (std::size_t i = 0; i < n; i += 50) rec.m_m_b[i] += Vec3(30.0, -20.0, 10.0);
  CalibrationOptions o;
  o.model = CalibrationModel::attitude_aided;
  const CalibrationResult r = calibrate_with_attitude(rec.m_m_b, rec.C_b_n, m_n, o);
  expect_ok(r);
  const double tol_W = 5.0 * 0.1 / (m_n.norm() * std::sqrt(n / 3.0));
  EXPECT_LT((r.calibration.W - (Mat3::Identity() + s.soft_iron_M)).cwiseAbs().maxCoeff(), tol_W);
  EXPECT_EQ(r.outliers, n / 50);
}

// ---- refusals ----

TEST(CalibrationRefusal, TooFewSamplesSuggestsAModelWithFewerParameters) {
  const auto rec = simulate_uniform(20, example_field_n(), kHardIron, symmetric_M(), 0.1, 1);
  const CalibrationResult r = calibrate_magnetometer(rec.m_m_b, CalibrationOptions{});
  EXPECT_EQ(r.status, CalibrationStatus::refused);
  EXPECT_EQ(r.reason, RefusalReason::too_few_samples);
  ASSERT_TRUE(r.suggested_model.has_value());
  EXPECT_EQ(*r.suggested_model, CalibrationModel::diagonal);  // 20 >= 3 x 6
  EXPECT_NE(r.message.find("27"), std::string::npos) << r.message;
}

TEST(CalibrationRefusal, RotationAboutOneAxisOnly) {
  // A flat compass swing: yaw only, level.
  const auto rec = simulate(2000, example_field_n(), kHardIron, symmetric_M(), 0.1, 2, [](std::mt19937_64& g) {
    return Euler{0.0, 0.0, std::uniform_real_distribution<double>(0.0, kTwoPi)(g)};
  });
  for (const CalibrationModel m : {CalibrationModel::sphere, CalibrationModel::ellipsoid}) {
    CalibrationOptions o;
    o.model = m;
    const CalibrationResult r = calibrate_magnetometer(rec.m_m_b, o);
    EXPECT_EQ(r.status, CalibrationStatus::refused);
    EXPECT_EQ(r.reason, RefusalReason::single_axis_rotation) << r.message;
    EXPECT_FALSE(r.suggested_model.has_value());
  }
  // Attitude-aided: the body-frame field (H cos, -H sin, Z) has a constant z, so W's third column and b mix.
  CalibrationOptions o;
  o.model = CalibrationModel::attitude_aided;
  const CalibrationResult r = calibrate_with_attitude(rec.m_m_b, rec.C_b_n, example_field_n(), o);
  EXPECT_EQ(r.reason, RefusalReason::single_axis_rotation) << r.message;
}

TEST(CalibrationRefusal, LowCoverageSuggestsTheModelTheCoverageSupports) {
  // Attitudes within +/-10 deg of level and yaw within +/-60 deg: a patch of the sphere of directions.
  const auto rec = simulate(3000, example_field_n(), kHardIron, symmetric_M(), 0.1, 3, [](std::mt19937_64& g) {
    std::uniform_real_distribution<double> tilt(-deg_to_rad(10.0), deg_to_rad(10.0));
    std::uniform_real_distribution<double> yaw(-deg_to_rad(60.0), deg_to_rad(60.0));
    return Euler{tilt(g), tilt(g), yaw(g)};
  });
  const CalibrationResult r = calibrate_magnetometer(rec.m_m_b, CalibrationOptions{});
  EXPECT_EQ(r.status, CalibrationStatus::refused);
  EXPECT_EQ(r.reason, RefusalReason::low_coverage) << r.message;
  EXPECT_LT(r.coverage, kMinCoverageEllipsoid);
  EXPECT_GE(r.coverage, kMinCoverageSphere);
  EXPECT_EQ(r.suggested_model, CalibrationModel::sphere);
  // The suggestion is a model that calibrates these data.
  CalibrationOptions o;
  o.model = *r.suggested_model;
  EXPECT_EQ(calibrate_magnetometer(rec.m_m_b, o).status, CalibrationStatus::ok);
}

TEST(CalibrationRefusal, HyperboloidIsNotAnEllipsoid) {
  // Points on the hyperboloid of one sheet x^2 + y^2 - z^2 = R^2, |z| <= R: spread in 3-D, 70 % coverage.
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vec3> m;
  const double R = 40.0;
  for (int i = 0; i < 3000; ++i) {
    const double z = R * u(rng), phi = kPi * u(rng), rho = std::sqrt(R * R + z * z);
    m.emplace_back(rho * std::cos(phi), rho * std::sin(phi), z);
  }
  const CalibrationResult r = calibrate_magnetometer(m, CalibrationOptions{});
  EXPECT_EQ(r.status, CalibrationStatus::refused);
  EXPECT_EQ(r.reason, RefusalReason::not_an_ellipsoid) << r.message;
}

TEST(CalibrationRefusal, PoorlyDeterminedParametersAreIllConditioned) {
  // Tilt within +/-10 deg, full yaw: a band around the sphere; the diagonal scales and the hard iron along the
  // band's axis trade off (condition number in the hundreds), the sphere is still determined.
  const auto rec = simulate(3000, example_field_n(), kHardIron, Mat3::Zero(), 0.2, 6, [](std::mt19937_64& g) {
    std::uniform_real_distribution<double> tilt(-deg_to_rad(10.0), deg_to_rad(10.0));
    return Euler{tilt(g), tilt(g), std::uniform_real_distribution<double>(0.0, kTwoPi)(g)};
  });
  CalibrationOptions o;
  o.model = CalibrationModel::diagonal;
  const CalibrationResult r = calibrate_magnetometer(rec.m_m_b, o);
  EXPECT_EQ(r.status, CalibrationStatus::refused);
  EXPECT_EQ(r.reason, RefusalReason::ill_conditioned) << r.message;
  EXPECT_GT(r.condition_number, kMaxConditionNumber);
  EXPECT_EQ(r.suggested_model, CalibrationModel::sphere);
}

TEST(CalibrationRefusal, AttitudeAidedNeedsAttitudes) {
  const auto rec = simulate_uniform(200, example_field_n(), kHardIron, symmetric_M(), 0.1, 5);
  CalibrationOptions o;
  o.model = CalibrationModel::attitude_aided;
  EXPECT_EQ(calibrate_magnetometer(rec.m_m_b, o).status, CalibrationStatus::refused);
  const std::vector<Mat3> short_attitudes(rec.C_b_n.begin(), rec.C_b_n.begin() + 100);
  EXPECT_EQ(calibrate_with_attitude(rec.m_m_b, short_attitudes, example_field_n(), o).reason,
            RefusalReason::too_few_samples);
}

// ---- coverage, names, JSON ----

TEST(Coverage, CellsAreEqualAreaAndCounted) {
  EXPECT_EQ(direction_coverage(std::vector<Vec3>{}), 0.0);
  EXPECT_EQ(direction_coverage(std::vector<Vec3>{Vec3(1, 0, 0), Vec3(2, 0, 0), Vec3::Zero()}), 0.01);
  // One direction in each band and sector: (z, phi) at the cell centres.
  std::vector<Vec3> v;
  for (int b = 0; b < 10; ++b)
    for (int s = 0; s < 10; ++s) {
      const double z = -1.0 + 0.2 * (b + 0.5), phi = -kPi + kTwoPi * (s + 0.5) / 10.0, h = std::sqrt(1 - z * z);
      v.emplace_back(h * std::cos(phi), h * std::sin(phi), z);
    }
  EXPECT_DOUBLE_EQ(direction_coverage(v), 1.0);
}

TEST(CalibrationJson, IsALoadableCalibrationFile) {
  const Vec3 m_n = example_field_n();
  const auto rec = simulate_uniform(1000, m_n, kHardIron, symmetric_M(), 0.1, 8);
  const CalibrationResult r = calibrate_magnetometer(rec.m_m_b, CalibrationOptions{});
  expect_ok(r);
  const nlohmann::json j = calibration_result_json(r);
  for (const char* k : {"hard_iron", "soft_iron", "correction", "field_magnitude", "method", "residual_rms",
                        "fit_error_percent", "coverage", "condition_number", "samples_used", "status"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["method"], "ellipsoid");
  EXPECT_EQ(j["status"], "ok");
  const MagCalibration back = calibration_from_json(j, "test");
  EXPECT_LT((back.W - r.calibration.W).norm(), 1e-15);
  EXPECT_LT((back.hard_iron_s - r.calibration.hard_iron_s).norm(), 1e-15);
}

// Every key calibration_result_json can write, and the ones maghead calibrate adds (repeated_rows_removed,
// mag_axes_fit), are read back by the calibration file's reader: a file `calibrate` writes is one `heading` reads.
TEST(CalibrationJson, EveryKeyWrittenIsRead) {
  const auto rec = simulate_uniform(1000, example_field_n(), kHardIron, symmetric_M(), 0.1, 8);
  CalibrationResult r = calibrate_magnetometer(rec.m_m_b, CalibrationOptions{});
  expect_ok(r);
  r.status = CalibrationStatus::poor;  // adds `reason`
  r.message = "a reason";
  r.model_choice = "a choice";
  ConsistencyCheck k;
  k.axes_fit = Mat3::Identity();
  r.consistency = k;
  r.deviation_before = r.deviation_after = DeviationCurve{};
  r.horizontal_field_given = false;  // a note more
  nlohmann::json j = calibration_result_json(r);
  for (const char* key : {"reason", "model_selection", "consistency", "deviation", "notes"})
    ASSERT_TRUE(j.contains(key)) << key;
  j["repeated_rows_removed"] = 3;
  j["mag_axes_fit"] = "y,x,-z";
  const CalibrationFile f = calibration_file_from_json(j, "test");
  EXPECT_EQ(f.mag_axes_fit, std::optional<std::string>("y,x,-z"));
  j["mag_axes_fit"] = "x,x,z";
  try {
    (void)calibration_file_from_json(j, "cal.json");
    ADD_FAILURE() << "a malformed mag_axes_fit was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cal.json: key 'mag_axes_fit': magnetometer axes 'x,x,z'"), std::string::npos)
        << e.what();
  }
}

TEST(CalibrationNames, RoundTrip) {
  for (const CalibrationModel m : {CalibrationModel::sphere, CalibrationModel::diagonal, CalibrationModel::ellipsoid,
                                   CalibrationModel::attitude_aided})
    EXPECT_EQ(parse_calibration_model(calibration_model_name(m)), m);
  EXPECT_FALSE(parse_calibration_model("Ellipsoid").has_value());
}

}  // namespace
}  // namespace maghead
