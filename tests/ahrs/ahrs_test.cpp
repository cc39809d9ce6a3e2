// The AHRS on synthetic recordings with known truth (ahrs_sim.hpp): convergence, bias, disturbances, consistency.
#include "maghead/ahrs.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "ahrs_sim.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"

namespace maghead {
namespace {

using test::attitude_error_n;
using test::quat_from_euler;
using test::SimConfig;
using test::simulate;

std::vector<AhrsOutput> run(AhrsFilter& f, const std::vector<AhrsSample>& in) {
  std::vector<AhrsOutput> out(in.size());
  f.update(in, out);
  return out;
}
std::vector<AhrsOutput> run(const AhrsSettings& s, const std::vector<AhrsSample>& in) {
  AhrsFilter f(s);
  return run(f, in);
}

// A learned hard-iron change d_m, uT: the magnetometer noise averaged over the rotation plus the attitude
// uncertainty times F.
constexpr double kIronTol_uT = 0.5;

// Settings whose noise model matches the simulation exactly (white noise, no low-pass, no correlation inflation):
// the filter is then near-optimal and its covariance can be tested for consistency.
AhrsSettings matched(const SimConfig& c) {
  AhrsSettings s;
  s.params.gyro_noise_rad_s_sqrt_hz = c.gyro_noise;
  s.params.gyro_bias_rw_rad_s2_sqrt_hz = 1e-7;
  s.params.gyro_scale_sigma = 0.0;
  s.params.gyro_heading_scale_sigma = 0.0;
  s.params.acc_tau_s = 0.0;
  s.params.acc_sigma_rad = c.acc_noise / 9.80665;
  s.params.acc_lin_gain = 0.0;
  s.params.acc_rate_gain_s = 0.0;
  const double H = c.F_uT * std::cos(c.dip_rad);
  s.params.mag_heading_sigma_rad = c.mag_noise / H;
  s.params.mag_corr_time_s = 0.0;
  s.params.mag_vector_sigma_rel = c.mag_noise / c.F_uT;
  s.declination_rad = c.declination_rad;
  return s;
}

// A rotating and tilting body: heading turns at 20 deg/s, roll and pitch oscillate by 20 and 15 deg (coning).
Quat coning(double t) { return quat_from_euler(0.35 * std::sin(0.9 * t), 0.26 * std::cos(0.7 * t), 0.35 * t); }

double heading_error_deg(const Quat& est, const Quat& truth) {
  return rad_to_deg(std::abs(attitude_error_n(est, truth).z()));
}
double tilt_error_deg(const Quat& est, const Quat& truth) {
  return rad_to_deg(attitude_error_n(est, truth).head<2>().norm());
}

// The largest tilt and heading errors from sample `from` on, deg.
double max_tilt_error_deg(const std::vector<AhrsOutput>& out, const std::vector<Quat>& truth, std::size_t from) {
  double m = 0;
  for (std::size_t i = from; i < out.size(); ++i) m = std::max(m, tilt_error_deg(out[i].q_n_b, truth[i]));
  return m;
}
double max_heading_error_deg(const std::vector<AhrsOutput>& out, const std::vector<Quat>& truth, std::size_t from) {
  double m = 0;
  for (std::size_t i = from; i < out.size(); ++i) m = std::max(m, heading_error_deg(out[i].q_n_b, truth[i]));
  return m;
}

TEST(Ahrs, StaticLevelConvergesAndLearnsBiasAtRest) {
  SimConfig c;
  c.duration_s = 20.0;
  c.bias_b = Vec3(0.01, -0.006, 0.004);  // 0.6 deg/s: a MEMS turn-on bias
  const auto d = simulate(c, [](double) { return quat_from_euler(0.05, -0.1, 1.0); });
  AhrsSettings s;
  const auto out = run(s, d.samples);
  // At rest the gyro measures its bias: after T = 20 - 1.5 s of rest, sigma = N_g / sqrt(T) ~ 2.3e-5 rad/s;
  // 5 sigma plus the 1.7e-4 rad/s floor the filter assumes for residual motion (sqrt(3e-8)).
  constexpr double kBiasTol_rad_s = 5 * 2.3e-5 + 1.7e-4;
  EXPECT_NEAR(out.back().gyro_bias_b.x(), c.bias_b.x(), kBiasTol_rad_s);
  EXPECT_NEAR(out.back().gyro_bias_b.y(), c.bias_b.y(), kBiasTol_rad_s);
  EXPECT_NEAR(out.back().gyro_bias_b.z(), c.bias_b.z(), kBiasTol_rad_s);
  EXPECT_TRUE(out.back().flags & kAhrsRest);
  // Tilt: the bias (0.6 deg/s) goes unmeasured for the 2 s the rest detector needs (rest_time_s 1.5 s +
  // rest_confirm_s 0.5 s): 1.2 deg of tilt, which the bias update takes back through the tilt-bias correlation
  // and the accelerometer (noise 0.03 m/s^2, 0.18 deg per sample, averaged) removes slowly at rest: within 2 of the
  // filter's own inclination sigmas and below 0.5 deg (less than half the drift). Heading: 0.2 uT on H = 22 uT
  // (0.5 deg per sample) averaged.
  constexpr double kTiltTol_deg = 0.5, kHeadingTol_deg = 0.5;
  EXPECT_LT(tilt_error_deg(out.back().q_n_b, d.truth.back()), kTiltTol_deg);
  EXPECT_LT(tilt_error_deg(out.back().q_n_b, d.truth.back()), 2 * rad_to_deg(out.back().inclination_sigma_rad));
  EXPECT_LT(heading_error_deg(out.back().q_n_b, d.truth.back()), kHeadingTol_deg);
}

// The rest detector low-passes its deviations (0.5 s), so it still says "rest" for a moment after motion starts;
// those epochs must not measure the bias (they would take the first rotation for bias). Rest 10 s, then the roll
// rate ramps up at 0.4 rad/s^2 (0.2 rad/s after 0.5 s): the bias stays what rest measured.
TEST(Ahrs, MotionOnsetIsNotTakenForBias) {
  SimConfig c;
  c.duration_s = 12.0;
  c.bias_b = Vec3(0.003, -0.002, 0.004);
  constexpr double kOnset_s = 10.0, kRamp_rad_s2 = 0.4;
  const auto d = simulate(c, [&](double t) {
    const double u = std::max(0.0, t - kOnset_s);
    return quat_from_euler(0.5 * kRamp_rad_s2 * u * u, 0.0, 1.0);
  });
  const auto out = run(AhrsSettings{}, d.samples);
  // After 8.5 s of rest the bias is known to N_g / sqrt(8.5 s) ~ 3.4e-5 rad/s plus the 1.7e-4 rad/s floor. One
  // 20 ms epoch of the ramp's first 0.3 s taken as rest would move it by ~0.06 rad/s x (its share of the rest
  // information): the bound is the rest accuracy, 5 sigma.
  constexpr double kBiasTol_rad_s = 5 * 3.4e-5 + 1.7e-4;
  EXPECT_NEAR(out.back().gyro_bias_b.x(), c.bias_b.x(), kBiasTol_rad_s);
  EXPECT_NEAR(out.back().gyro_bias_b.y(), c.bias_b.y(), kBiasTol_rad_s);
  EXPECT_NEAR(out.back().gyro_bias_b.z(), c.bias_b.z(), kBiasTol_rad_s);
  EXPECT_FALSE(out.back().flags & kAhrsRest);
}

TEST(Ahrs, InitialisesFromLevellingAndCompassWithinSeconds) {
  SimConfig c;
  c.duration_s = 3.0;
  const Quat q0 = quat_from_euler(-0.3, 0.4, 4.0);
  const auto d = simulate(c, [&](double) { return q0; });
  const auto out = run(AhrsSettings{}, d.samples);
  // First sample: levelling and compass of one noisy sample: 0.03/9.8 rad tilt, 0.2/22 rad heading, times ~3
  // for the tilt-to-heading coupling at 63 deg dip; after 3 s the filter has averaged them.
  EXPECT_LT(tilt_error_deg(out.front().q_n_b, q0), 1.0);
  EXPECT_LT(heading_error_deg(out.front().q_n_b, q0), 3.0);
  EXPECT_TRUE(out.front().flags & kAhrsInit);
  EXPECT_LT(tilt_error_deg(out.back().q_n_b, q0), 0.3);
  EXPECT_LT(heading_error_deg(out.back().q_n_b, q0), 0.7);
}

// A knock at switch-on: the first accelerometer sample is 0.5 m/s^2 off (2.9 deg of tilt), the levelling takes it.
// The low-pass starts as the running mean of the samples after it, so the knock is gone one window (acc_tau_s)
// later. Bound at 4 s: the levelling's share after 200 epochs of measurement variance (2 tau / dt) acc_sigma^2
// against its prior init_tilt_sigma^2 (~1/200 of 2.9 deg, 0.015 deg), plus the mean's noise (0.03 m/s^2 over
// 300 samples, 0.006 deg), times 5. Started from the first sample, the low-pass held the knock for a window and the
// filter, weighing its first measurements most, kept 2.1 deg of it after 4 s and 0.4 deg after 20 s (now 0.02 and
// 0.01).
TEST(Ahrs, AKnockAtSwitchOnIsAveragedAwayWithinOneLowPassWindow) {
  SimConfig c;
  c.duration_s = 4.0;
  const Quat q0 = quat_from_euler(0.2, -0.1, 2.0);
  auto d = simulate(c, [&](double) { return q0; });
  d.samples.front().acc_s.x() += 0.5;
  const auto out = run(AhrsSettings{}, d.samples);
  EXPECT_GT(tilt_error_deg(out.front().q_n_b, q0), 2.5);
  constexpr double kTiltTol_deg = 0.1;
  EXPECT_LT(tilt_error_deg(out.back().q_n_b, q0), kTiltTol_deg);
}

TEST(Ahrs, ConingWithBiasTracksAttitudeAndEstimatesBiasInMotion) {
  SimConfig c;
  c.duration_s = 120.0;
  c.bias_b = Vec3(0.008, -0.005, 0.006);
  const auto d = simulate(c, coning);
  const auto out = run(AhrsSettings{}, d.samples);
  // No rest at all: the bias comes from the accelerometer and magnetometer through the motion. Bound: a fifth of
  // the bias (0.11 deg/s), against the 0.6 deg/s it started from.
  constexpr double kBiasTol_rad_s = 2e-3;
  EXPECT_LT((out.back().gyro_bias_b - c.bias_b).norm(), kBiasTol_rad_s);
  // Default (field) tuning on clean data: 1 deg tilt, 2 deg heading (the defaults trust the sensors less than the
  // simulation deserves: BROAD's correlated errors).
  EXPECT_LT(max_tilt_error_deg(out, d.truth, 3000), 1.0);
  EXPECT_LT(max_heading_error_deg(out, d.truth, 3000), 2.0);
}

// A navigation-grade accelerometer (acc_sigma_rad 1e-5, 10 urad): the low-passed gravity is then trusted almost
// outright, every epoch. Each bias correction must also be taken out of the low-pass's history (the window was
// integrated with the old bias): counted again at every epoch, it made the loop unstable (BROAD: heading errors of
// 50-100 deg at acc_sigma_rad <= 2e-5). Bounds: those of the coning test above.
TEST(Ahrs, NearlyExactAccelerometerTrustStaysStable) {
  SimConfig c;
  c.duration_s = 120.0;
  c.bias_b = Vec3(0.008, -0.005, 0.006);
  c.acc_noise = 0.003;  // 0.3 mg per sample
  const auto d = simulate(c, coning);
  for (const double acc_sigma_rad : {1e-5, 1e-6}) {
    AhrsSettings s;
    s.params.acc_sigma_rad = acc_sigma_rad;
    s.params.acc_lin_gain = 0.0;
    const auto out = run(s, d.samples);
    EXPECT_LT(max_tilt_error_deg(out, d.truth, 3000), 1.0) << acc_sigma_rad;
    EXPECT_LT(max_heading_error_deg(out, d.truth, 3000), 2.0) << acc_sigma_rad;
    EXPECT_LT((out.back().gyro_bias_b - c.bias_b).norm(), 2e-3) << acc_sigma_rad;
  }
}

// While d_m has never been opened its rows and columns of P are zero and the filter updates the 6 x 6 block only
// (ahrs_internal.hpp). Identity: the full 9-state arithmetic on the same zero blocks (forced through set_state's
// iron_cov) gives the same numbers, to rounding (1e-12, a few ulp of a 1 rad quantity after 12 000 steps).
TEST(Ahrs, SixStatePathEqualsFullArithmeticWhileIronIsClosed) {
  SimConfig c;
  c.duration_s = 120.0;
  c.bias_b = Vec3(0.008, -0.005, 0.006);
  const auto d = simulate(c, coning);
  AhrsFilter fast{AhrsSettings{}}, full{AhrsSettings{}};
  fast.update(d.samples.front());
  full.update(d.samples.front());
  AhrsState st = full.get_state();
  st.iron_cov = true;
  full.set_state(st);
  constexpr double kTol = 1e-12;
  for (std::size_t i = 1; i < d.samples.size(); ++i) {
    const AhrsOutput a = fast.update(d.samples[i]), b = full.update(d.samples[i]);
    ASSERT_NEAR(a.q_n_b.angularDistance(b.q_n_b), 0.0, kTol) << "sample " << i;
    ASSERT_NEAR((a.gyro_bias_b - b.gyro_bias_b).norm(), 0.0, kTol) << "sample " << i;
    ASSERT_NEAR(a.heading_sigma_rad, b.heading_sigma_rad, kTol) << "sample " << i;
  }
  EXPECT_FALSE(fast.get_state().iron_cov);
  EXPECT_TRUE(fast.get_state().P.bottomRows<3>().isZero(0.0));
}

// The accelerometer's low-pass (3 s) shows a bias error through the tilt it built up over the filter's window,
// not the current one: modelled (acc_measurement_n: lowpass(delta_theta) = delta_theta + (A - lowpass(A)) delta_b,
// A = integral of C_n_b dt), the bias is learned in motion to a small part of itself. Without the model the
// rotating bias error is seen up to 90 deg late and the estimate ends 3.3e-3 rad/s off (this test, measured).
TEST(Ahrs, LowPassLagIsInTheAccelerometerModel) {
  SimConfig c;
  c.duration_s = 120.0;
  c.bias_b = Vec3(0.008, -0.005, 0.006);  // 0.6 deg/s, no rest to learn it
  const auto d = simulate(c, coning);
  const auto out = run(AhrsSettings{}, d.samples);
  // Bound: 6 % of the bias (5e-4 rad/s, 0.03 deg/s); the gyro noise alone (1e-4 rad/s/sqrt(Hz)) averages to 1e-5
  // rad/s over the 100 s of motion, the scale-factor noise of the default model (0.5 % of ~0.5 rad/s) dominates.
  constexpr double kBiasTol_rad_s = 5e-4;
  EXPECT_LT((out.back().gyro_bias_b - c.bias_b).norm(), kBiasTol_rad_s);
  // Once learned (after 60 s), the tilt stays within what 5e-4 rad/s does over the 3 s window: 0.1 deg, doubled.
  EXPECT_LT(max_tilt_error_deg(out, d.truth, 6000), 0.2);
}

TEST(Ahrs, LinearAccelerationBurstsDoNotTiltTheEstimate) {
  SimConfig c;
  c.duration_s = 60.0;
  // Back-and-forth bursts of 3 m/s^2 (0.3 g) along north for 2 s every 10 s: a compass would tilt by 17 deg.
  c.lin_acc_n = [](double t) {
    const double ph = std::fmod(t, 10.0);
    return ph > 5.0 && ph < 7.0 ? Vec3(3.0 * std::sin(kPi * (ph - 5.0)), 0, 0) : Vec3::Zero();
  };
  const auto d = simulate(c, coning);
  const auto out = run(AhrsSettings{}, d.samples);
  const double max_tilt = max_tilt_error_deg(out, d.truth, 1000);
  // The low-pass in the gyro-held frame averages the +/- 3 m/s^2 swing (zero mean per burst) to well below
  // 0.1 g: bound 1.5 deg, a tenth of the compass's error.
  EXPECT_LT(max_tilt, 1.5);
  std::size_t flagged = 0;
  for (const auto& o : out) flagged += (o.flags & kAhrsLinAcc) != 0;
  EXPECT_GT(flagged, 100u);
  // Without the low-pass (acc_tau_s 0) each sample is its own gravity measurement, and the linear-acceleration
  // variance passes whole (the low-pass's gain, 1): the bursts are down-weighted by their own size, and the same
  // bound holds (measured 0.1 deg; with the variance the low-pass would leave, 16 deg, the compass's tilt).
  AhrsSettings raw;
  raw.params.acc_tau_s = 0.0;
  EXPECT_LT(max_tilt_error_deg(run(raw, d.samples), d.truth, 1000), 1.5);
}

TEST(Ahrs, SustainedAccelerationIsRejectedOnTheLowPassedMagnitude) {
  // A vehicle at rest for 10 s, then 0.6 g forward for 8 s (north, level) and at rest again: no back-and-forth
  // that the low-pass could average, so the window's "gravity" tilts towards atan(0.6) = 31 deg. Its magnitude,
  // sqrt(1 + 0.6^2) = 1.17 g, gives it away once the low-pass has taken in 0.46 g (acc_reject_rel 0.1).
  SimConfig c;
  c.duration_s = 30.0;
  static constexpr double kAcc_m_s2 = 0.6 * 9.80665;
  c.lin_acc_n = [](double t) { return t > 10.0 && t < 18.0 ? Vec3(kAcc_m_s2, 0, 0) : Vec3(Vec3::Zero()); };
  const auto d = simulate(c, [](double) { return quat_from_euler(0.0, 0.0, 0.5); });
  AhrsSettings off;
  off.params.acc_reject_rel = 10.0;  // never
  const auto out = run(AhrsSettings{}, d.samples), out_off = run(off, d.samples);
  double tilt = 0, tilt_off = 0, tilt_onset = -1, tilt_rejected = 0;
  std::size_t flagged = 0;
  bool first_stretch = true;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const double e = tilt_error_deg(out[i].q_n_b, d.truth[i]);
    tilt = std::max(tilt, e);
    tilt_off = std::max(tilt_off, tilt_error_deg(out_off[i].q_n_b, d.truth[i]));
    if (out[i].flags & kAhrsAccRejected) {
      ++flagged;
      EXPECT_GT(0.01 * double(i), 10.0);  // only once the acceleration has begun
      if (first_stretch) {
        if (tilt_onset < 0) tilt_onset = e;
        tilt_rejected = std::max(tilt_rejected, e);
      }
    } else if (tilt_onset >= 0) {
      first_stretch = false;
    }
  }
  EXPECT_GT(flagged, 100u);  // more than a second of the 8 (100 Hz)
  // While rejected the estimate holds what the gyro keeps: 1e-4 rad/s/sqrt(Hz) over < 8 s is 3e-4 rad (0.02 deg);
  // bound 0.05 deg. Over the whole run the test can only help.
  EXPECT_LT(tilt_rejected - tilt_onset, 0.05);
  EXPECT_LT(tilt, tilt_off);
}

TEST(Ahrs, FreeFallIsNotTakenForGravityAndATapIsAveraged) {
  // Coning with 0.6 s of free fall (specific force zero) at t = 30 s and a 20 ms tap of 3 g at t = 40 s. Every
  // sample enters the low-pass: the free fall only shortens the window's gravity (its direction is unchanged)
  // and the tap is averaged like any acceleration; neither tilts the estimate beyond the coning bound of
  // LinearAccelerationBurstsDoNotTiltTheEstimate (1.5 deg), and one tap is not rejected.
  SimConfig c;
  c.duration_s = 50.0;
  c.lin_acc_n = [](double t) {
    if (t > 30.0 && t < 30.6) return Vec3(0, 0, 9.80665);
    if (t > 40.0 && t < 40.02) return Vec3(0, 3.0 * 9.80665, 0);
    return Vec3(Vec3::Zero());
  };
  const auto d = simulate(c, coning);
  const auto out = run(AhrsSettings{}, d.samples);
  const double max_tilt = max_tilt_error_deg(out, d.truth, 1000);
  EXPECT_LT(max_tilt, 1.5);
  for (std::size_t i = 3900; i < out.size(); ++i) EXPECT_FALSE(out[i].flags & kAhrsAccRejected) << i;
}

TEST(Ahrs, EnvironmentalDisturbanceIsFlaggedRejectedAndLeavesRollPitch) {
  SimConfig c;
  c.duration_s = 60.0;
  c.bias_b = Vec3(0.003, 0.002, -0.004);
  SimConfig cd = c;
  // An anomaly of (0, 8, 12) uT from 30 s to 40 s: followed blindly it turns the heading by atan(8 / 21.8) = 20 deg;
  // it raises |m| by 24 % (norm check).
  cd.anomaly_n = [](double t) { return t > 30.0 && t < 40.0 ? Vec3(0, 8.0, 12.0) : Vec3::Zero(); };
  const auto d0 = simulate(c, coning), d1 = simulate(cd, coning);
  const auto o0 = run(AhrsSettings{}, d0.samples), o1 = run(AhrsSettings{}, d1.samples);
  std::size_t in_window = 0, rejected = 0, flagged = 0;
  double max_heading = 0, max_rp_diff = 0;
  for (std::size_t i = 0; i < o1.size(); ++i) {
    const double t = double(i) / c.rate_hz;
    if (t > 30.1 && t < 39.9) {
      ++in_window;
      rejected += (o1[i].flags & kAhrsMagRejected) != 0;
      flagged += (o1[i].flags & (kAhrsMagRejected | kAhrsMagNorm | kAhrsMagDip | kAhrsIronUnobs)) != 0;
    }
    if (t > 5.0) max_heading = std::max(max_heading, heading_error_deg(o1[i].q_n_b, d1.truth[i]));
    max_rp_diff =
        std::max({max_rp_diff, std::abs(o1[i].roll_rad - o0[i].roll_rad), std::abs(o1[i].pitch_rad - o0[i].pitch_rad)});
  }
  // Flagged and rejected for the heading except where the body-fixed hypothesis was tried (d_m opened after 1 s,
  // trusted after 0.5 rad of consistent rotation, then contradicted as the body turns on).
  EXPECT_GT(double(flagged), 0.65 * double(in_window));
  EXPECT_GT(double(rejected), 0.65 * double(in_window));
  // Gyro-only for 10 s with the bias known to ~1e-4 rad/s: ~0.1 deg of drift, plus the undisturbed error.
  EXPECT_LT(max_heading, 3.0);
  // Roll and pitch: the same as without the anomaly up to the covariance differences of the two runs (the
  // magnetometer's own gain on them is zero: HeadingOnlyUpdateNeverTilts); an anomaly fused into the tilt would
  // move them by degrees.
  EXPECT_LT(rad_to_deg(max_rp_diff), 0.1);
}

TEST(Ahrs, HeadingOnlyUpdateNeverTilts) {
  AhrsSettings s;
  AhrsFilter f(s);
  AhrsSample a;
  a.acc_s = Vec3(0, 0, -9.80665);
  a.mag_s = Vec3(20, 0, 40);
  f.update(a);
  AhrsState st = f.get_state();
  st.P.topLeftCorner<3, 3>() << 1e-3, 4e-4, 3e-4, 4e-4, 1e-3, 5e-4, 3e-4, 5e-4, 1e-2;  // correlated tilt/heading
  f.set_state(st);
  const auto before = f.output();
  // A field 30 deg off in heading and 20 deg off in dip (norm kept: accepted until the reference is known).
  const Vec3 m_b = Eigen::AngleAxisd(0.5, Vec3::UnitZ()) * Eigen::AngleAxisd(0.35, Vec3::UnitY()) * Vec3(20, 0, 40);
  f.update_mag(m_b, 0.01);
  const auto after = f.output();
  EXPECT_NEAR(after.roll_rad, before.roll_rad, 1e-12);
  EXPECT_NEAR(after.pitch_rad, before.pitch_rad, 1e-12);
  EXPECT_GT(std::abs(wrap_difference_rad(after.true_heading_rad - before.true_heading_rad)), 1e-3);
  // Covariance stays symmetric positive semi-definite (Joseph form with the modified gain).
  const auto& P = f.get_state().P;
  EXPECT_LT((P - P.transpose()).cwiseAbs().maxCoeff(), 1e-15);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> es(P);
  EXPECT_GT(es.eigenvalues().minCoeff(), -1e-15);
}

TEST(Ahrs, BodyFixedHardIronChangeIsLearnedThroughRotation) {
  SimConfig c;
  c.duration_s = 90.0;
  c.bias_b = Vec3(0.002, -0.003, 0.001);
  const Vec3 b_m(1.0, -0.5, -8.0);  // an attached magnet: (1, -0.5, -8) uT in body axes from 30 s on
  c.iron_b = [&](double t) { return t > 30.0 ? b_m : Vec3::Zero(); };
  const auto d = simulate(c, coning);
  AhrsFilter f(AhrsSettings{});
  const auto out = run(f, d.samples);
  EXPECT_LT((f.get_state().iron_b - b_m).norm(), kIronTol_uT);  // 6 % of the offset
  std::size_t flagged = 0;
  double max_heading = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const double t = double(i) / c.rate_hz;
    if (t > 31 && t < 60) flagged += (out[i].flags & kAhrsHardIron) != 0;
    if (t > 5) max_heading = std::max(max_heading, heading_error_deg(out[i].q_n_b, d.truth[i]));
  }
  EXPECT_GT(flagged, 2000u);
  // Followed blindly, 8 uT of vertical offset through a tilt of 20 deg moves heading by atan(8 sin 20 / 22) ~ 7 deg.
  EXPECT_LT(max_heading, 2.5);
}

// A strong magnet put on over 6 s (40 uT, the offsets of BROAD's 1-3 cm magnets): d_m opens at the first seconds of
// it and converges to the offset as it is then, with a covariance that the rest of the approach leaves far behind.
// The vector update's consistency test notices (normalised innovations far above 3) and d_m is put back to its
// prior, so that it learns the offset as it ends up instead of creeping toward it with the heading unfused.
TEST(Ahrs, HardIronIsRelearnedWhileTheMagnetIsStillBeingAttached) {
  SimConfig c;
  c.duration_s = 90.0;
  c.bias_b = Vec3(0.002, -0.003, 0.001);
  const Vec3 b_m(5.0, -2.0, -40.0);
  constexpr double kOn_s = 30.0, kRamp_s = 6.0;
  c.iron_b = [&](double t) {
    const double x = std::clamp((t - kOn_s) / kRamp_s, 0.0, 1.0);
    return Vec3(b_m * (x * x * (3.0 - 2.0 * x)));  // smoothstep: the magnet brought in by hand
  };
  const auto d = simulate(c, coning);
  AhrsFilter f(AhrsSettings{});
  const auto out = run(f, d.samples);
  EXPECT_LT((f.get_state().iron_b - b_m).norm(), kIronTol_uT);
  // Learned and the heading fused again within 10 s of the end of the approach (measured: 0.9 s, 0.13 uT off, the
  // heading within 0.25 deg; 1.8 s while d_m could be frozen at any normalised innovation below 9; without the
  // re-opening 18.6 s, with the gyro-only heading 3.6 deg off by then); the heading stays within its bound.
  double learned_at = -1.0, max_heading = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const double t = double(i) / c.rate_hz;
    const bool learned = (out[i].flags & kAhrsHardIron) && !(out[i].flags & (kAhrsIronUnobs | kAhrsMagRejected));
    if (t > kOn_s + kRamp_s && learned_at < 0 && learned) learned_at = t;
    if (t > 5) max_heading = std::max(max_heading, heading_error_deg(out[i].q_n_b, d.truth[i]));
  }
  EXPECT_GT(learned_at, 0.0);
  EXPECT_LT(learned_at, kOn_s + kRamp_s + 10.0);
  EXPECT_LT(max_heading, 2.5);
}

// Rotation and translation at once through a field that changes with position (10-16 uT per metre, twice the
// gradient of BROAD's lab, over +-0.6 m: up to ~10 uT, 20 % of F): over a short turn a change of the field looks like
// a body-fixed offset from the body, and d_m may be learned from it; but the body turns on, and the offset stops
// explaining the field. A d_m that fails so within mag_new_field_s of being learned was not body-fixed: it is
// dropped and held closed for mag_new_field_s (twice that after a second failure in a row), and the changing field
// is rejected by its norm and dip as any environmental disturbance. Compared with the same filter that never opens
// d_m (pure rejection): the RMS heading error within 15 % of it (the learning phase before the hypothesis fails),
// and hard_iron on less than 30 % of the time (measured over seeds 1-7: 7.7-9.0 %, RMS 0.97-1.04 times the
// rejection's). Before the rule d_m was learned and re-opened over and over: hard_iron on 68 % of the time, the RMS
// error 1.29 times the rejection's.
TEST(Ahrs, AFieldThatChangesWithPositionIsNotKeptAsABodyFixedOffset) {
  SimConfig c;
  c.duration_s = 120.0;
  c.bias_b = Vec3(0.002, -0.003, 0.001);
  Mat3 G;  // uT/m, symmetric and traceless (curl- and divergence-free)
  G << 4.0, 2.0, -6.0, 2.0, 8.0, 10.0, -6.0, 10.0, -12.0;
  c.anomaly_n = [&](double t) {
    const double u = std::max(0.0, t - 10.0);  // translation from 10 s on (the references are learned before)
    const Vec3 p(0.6 * std::sin(2 * kPi * u / 20.0), 0.4 * std::sin(2 * kPi * u / 13.0),
                 0.2 * std::sin(2 * kPi * u / 7.0));
    return Vec3(G * p);
  };
  const auto d = simulate(c, coning);
  AhrsSettings never_opened;
  never_opened.params.mag_iron_open_after_s = 1e9;
  const auto stats = [&](const std::vector<AhrsOutput>& out) {
    std::size_t flagged = 0, n = 0;
    double sq = 0;
    for (std::size_t i = std::size_t(10.0 * c.rate_hz); i < out.size(); ++i, ++n) {
      flagged += (out[i].flags & kAhrsHardIron) != 0;
      sq += std::pow(heading_error_deg(out[i].q_n_b, d.truth[i]), 2);
    }
    return std::pair{double(flagged) / double(n), std::sqrt(sq / double(n))};
  };
  const auto [flagged, rms_deg] = stats(run(AhrsSettings{}, d.samples));
  const auto [flagged_never, rms_never_deg] = stats(run(never_opened, d.samples));
  EXPECT_EQ(flagged_never, 0.0);
  EXPECT_LT(flagged, 0.3);
  EXPECT_LT(rms_deg, 1.15 * rms_never_deg);
}

// The magnet comes off while the body rests: m - d_m is then off the references while m fits them. Re-opening
// d_m would leave it unlearnable (no rotation at rest) and the heading unfused to the end; the filter drops d_m
// instead and fuses the magnetometer again.
TEST(Ahrs, HardIronIsDroppedWhenTheMagnetIsRemovedAtRest) {
  SimConfig c;
  c.duration_s = 120.0;
  c.bias_b = Vec3(0.002, -0.003, 0.001);
  const Vec3 b_m(1.0, -0.5, -8.0);  // attached from 20 s to 75 s
  c.iron_b = [&](double t) { return t > 20.0 && t < 75.0 ? b_m : Vec3::Zero(); };
  const auto attitude = [](double t) { return coning(std::min(t, 70.0)); };  // at rest from 70 s
  const auto d = simulate(c, attitude);
  const auto out = run(AhrsSettings{}, d.samples);
  std::size_t learned = 0, rejected_after = 0, after = 0, dropped = 0;
  double max_heading = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const double t = double(i) / c.rate_hz;
    if (t > 60 && t < 70) learned += (out[i].flags & kAhrsHardIron) != 0;
    // Events, not samples: a magnetometer decision's flags stay on until the next epoch's.
    dropped += (out[i].flags & kAhrsIronDropped) != 0 && (i == 0 || !(out[i - 1].flags & kAhrsIronDropped));
    if (t > 80) {
      ++after;
      rejected_after += (out[i].flags & kAhrsMagRejected) != 0;
      max_heading = std::max(max_heading, heading_error_deg(out[i].q_n_b, d.truth[i]));
    }
  }
  EXPECT_GT(learned, 900u);  // d_m learned during the rotation (10 s at 100 Hz, nearly all flagged)
  EXPECT_EQ(dropped, 1u);
  // Fused again: single readings may still fail the 6 % / 4 deg checks on noise (0.2 uT on 48 uT: rarely).
  EXPECT_LT(double(rejected_after), 0.02 * double(after));
  EXPECT_LT(max_heading, 2.5);  // the bound of the learning test above
  EXPECT_TRUE(AhrsFilter(AhrsSettings{}).get_state().iron_b.isZero());
}

TEST(Ahrs, CovarianceIsConsistentOverMonteCarloRuns) {
  // NEES of the attitude (3 dof) with the filter's noise model matching the simulation; N = 8 runs, every 50th
  // sample after 10 s. For a consistent filter the mean NEES is 3; with ~8 x 20 effectively independent samples
  // its 99 % interval is about [2.3, 3.8]; bounds [1.5, 6] allow for the linearisation.
  double nees = 0;
  std::size_t n = 0;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    SimConfig c;
    c.duration_s = 40.0;
    c.seed = seed;
    c.bias_b = Vec3(0.002, -0.001, 0.003);
    const auto d = simulate(c, coning);
    AhrsFilter f(matched(c));
    for (std::size_t i = 0; i < d.samples.size(); ++i) {
      f.update(d.samples[i]);
      if (i >= 1000 && i % 50 == 0) {
        const Vec3 e = attitude_error_n(f.get_state().q_n_b, d.truth[i]);
        const Mat3 P = f.get_state().P.topLeftCorner<3, 3>();
        nees += e.dot(P.ldlt().solve(e));
        ++n;
      }
    }
  }
  nees /= double(n);
  EXPECT_GT(nees, 1.5);
  EXPECT_LT(nees, 6.0);
}

TEST(Ahrs, CausalPrefixOutputEqualsOutputPrefix) {
  SimConfig c;
  c.duration_s = 20.0;
  const auto d = simulate(c, coning);
  const auto full = run(AhrsSettings{}, d.samples);
  std::vector<AhrsSample> prefix(d.samples.begin(), d.samples.begin() + 1234);
  const auto part = run(AhrsSettings{}, prefix);
  for (std::size_t i = 0; i < part.size(); ++i) {
    ASSERT_EQ(part[i].q_n_b.coeffs(), full[i].q_n_b.coeffs()) << i;
    ASSERT_EQ(part[i].heading_sigma_rad, full[i].heading_sigma_rad) << i;
    ASSERT_EQ(part[i].flags, full[i].flags) << i;
  }
}

TEST(Ahrs, HeldMagnetometerValuesAreNotFusedTwice) {
  SimConfig c;
  c.duration_s = 10.0;
  auto d = simulate(c, coning);
  auto held = d.samples, absent = d.samples;
  for (std::size_t i = 0; i < held.size(); ++i)
    if (i % 5) {
      held[i].mag_s = held[i - i % 5].mag_s;  // a 20 Hz magnetometer held in a 100 Hz stream
      absent[i].has_mag = false;
    }
  const auto oh = run(AhrsSettings{}, held), oa = run(AhrsSettings{}, absent);
  for (std::size_t i = 0; i < oh.size(); ++i) ASSERT_EQ(oh[i].q_n_b.coeffs(), oa[i].q_n_b.coeffs()) << i;
  EXPECT_TRUE(oh[1].flags & kAhrsMagHeld);
  EXPECT_TRUE(oa[1].flags & kAhrsNoMag);
}

TEST(Ahrs, TimeGoingBackwardsAndGapsAreFlagged) {
  SimConfig c;
  c.duration_s = 5.0;
  auto d = simulate(c, coning);
  AhrsFilter f(AhrsSettings{});
  for (std::size_t i = 0; i < 300; ++i) f.update(d.samples[i]);
  const AhrsState before = f.get_state();
  AhrsSample bad = d.samples[300];
  bad.dt_s = -0.01;
  const auto o = f.update(bad);
  EXPECT_TRUE(o.flags & kAhrsTime);
  EXPECT_EQ(f.get_state().q_n_b.coeffs(), before.q_n_b.coeffs());
  bad.dt_s = std::nan("");
  EXPECT_TRUE(f.update(bad).flags & kAhrsTime);
  const double sigma = f.output().heading_sigma_rad;
  AhrsSample gap = d.samples[300];
  gap.dt_s = 2.0;
  const auto og = f.update(gap);
  EXPECT_TRUE(og.flags & kAhrsGap);
  EXPECT_GT(og.heading_sigma_rad, sigma);
  EXPECT_TRUE(std::isfinite(og.true_heading_rad));
}

// A gap whose unknown rotation exceeds half a radian (detail::kGapRestartRad: 0.01 rad/s of possible motion over
// 50 s at rest) starts the filter again from the sample after it, keeping the gyro bias: a logger that stopped for
// a day, or a time stamp of 1e300, gave a heading sigma of 1e14 deg and, smoothed, zeros and NaN. The body is
// moved during the gap; each side is 20 s at rest, as in BiasConvergesAtRestAndTiltStaysSmall, whose tolerances
// hold after the restart too (the bias is already known there).
TEST(Ahrs, ALongGapStartsAgainKeepingTheBias) {
  SimConfig c;
  c.duration_s = 20.0;
  c.bias_b = Vec3(0.01, -0.006, 0.004);
  const auto before = simulate(c, [](double) { return quat_from_euler(0.05, -0.1, 1.0); });
  c.seed = 2;
  const auto after = simulate(c, [](double) { return quat_from_euler(-0.2, 0.15, -2.0); });
  constexpr double kTiltTol_deg = 0.5, kHeadingTol_deg = 0.5;
  for (const double gap_s : {86400.0, 1e300}) {
    std::vector<AhrsSample> in = before.samples;
    std::vector<Quat> truth = before.truth;
    const std::size_t k = in.size();
    in.insert(in.end(), after.samples.begin(), after.samples.end());
    truth.insert(truth.end(), after.truth.begin(), after.truth.end());
    in[k].dt_s = gap_s;
    const auto out = run(AhrsSettings{}, in);
    std::vector<AhrsOutput> sm(in.size());
    smooth_ahrs(AhrsSettings{}, in, sm);
    for (const std::vector<AhrsOutput>* o : {&out, static_cast<const std::vector<AhrsOutput>*>(&sm)})
      for (std::size_t i = 0; i < in.size(); ++i) {
        const AhrsOutput& r = (*o)[i];
        ASSERT_TRUE(std::isfinite(r.true_heading_rad) && std::isfinite(r.roll_rad) && std::isfinite(r.pitch_rad))
            << gap_s << " " << i;
        ASSERT_TRUE(r.heading_sigma_rad > 0.0 && r.heading_sigma_rad <= kPi) << gap_s << " " << i;
        ASSERT_TRUE(r.inclination_sigma_rad > 0.0 && r.inclination_sigma_rad <= kPi) << gap_s << " " << i;
      }
    EXPECT_TRUE(out[k].flags & kAhrsGap);
    EXPECT_TRUE(out[k].flags & kAhrsInit);
    EXPECT_FALSE(out[k - 1].flags & kAhrsInit);
    EXPECT_EQ(out[k].gyro_bias_b, out[k - 1].gyro_bias_b);  // kept as it was
    for (const std::vector<AhrsOutput>* o : {&out, static_cast<const std::vector<AhrsOutput>*>(&sm)}) {
      EXPECT_LT(tilt_error_deg(o->back().q_n_b, truth.back()), kTiltTol_deg) << gap_s;
      EXPECT_LT(heading_error_deg(o->back().q_n_b, truth.back()), kHeadingTol_deg) << gap_s;
      EXPECT_LT(heading_error_deg((*o)[k - 1].q_n_b, truth[k - 1]), kHeadingTol_deg) << gap_s;
    }
  }
  // A short gap at rest (0.2 s: 0.002 rad of possible motion) is propagated, not restarted.
  std::vector<AhrsSample> in = before.samples;
  in[1500].dt_s = 0.2;
  const auto out = run(AhrsSettings{}, in);
  EXPECT_TRUE(out[1500].flags & kAhrsGap);
  EXPECT_FALSE(out[1500].flags & kAhrsInit);
  EXPECT_LT(heading_error_deg(out[1500].q_n_b, before.truth[1500]), kHeadingTol_deg);
}

TEST(Ahrs, SmootherIsAtLeastAsGoodAsTheFilterAndMoreCertain) {
  SimConfig c;
  c.duration_s = 60.0;
  c.bias_b = Vec3(0.006, -0.004, 0.005);
  const auto d = simulate(c, coning);
  const auto rt = run(AhrsSettings{}, d.samples);
  std::vector<AhrsOutput> sm(d.samples.size());
  smooth_ahrs(AhrsSettings{}, d.samples, sm);
  double e_rt = 0, e_sm = 0, s_rt = 0, s_sm = 0;
  for (std::size_t i = 0; i < rt.size(); ++i) {
    e_rt += std::pow(heading_error_deg(rt[i].q_n_b, d.truth[i]), 2);
    e_sm += std::pow(heading_error_deg(sm[i].q_n_b, d.truth[i]), 2);
    s_rt += rt[i].heading_sigma_rad;
    s_sm += sm[i].heading_sigma_rad;
  }
  EXPECT_LT(e_sm, e_rt);
  EXPECT_LT(s_sm, s_rt);
  // The start no longer needs convergence: the first sample is as good as the rest.
  EXPECT_LT(heading_error_deg(sm.front().q_n_b, d.truth.front()), 1.0);
}

// A magnetometer 50 ms late (5 samples) in a 1.5 rad/s turn: its azimuth lags by w tau = 4.3 deg. With mag_delay_s
// set, each reading is compared with the attitude it was measured at: the heading is as good as without latency
// (the 0.5 deg of the other heading tests); without, it is biased toward the late azimuth. The smoother (its
// backward pass is handed each reading where it was measured) likewise.
TEST(Ahrs, MagnetometerLatencyIsCompensated) {
  SimConfig c;
  c.duration_s = 40.0;
  c.mag_delay_s = 0.05;
  const auto turn = [](double t) {
    return quat_from_euler(0.2 * std::sin(0.5 * t), 0.15 * std::cos(0.4 * t), 1.5 * t);
  };
  const auto d = simulate(c, turn);
  const std::size_t n = d.samples.size(), from = std::size_t(10.0 * c.rate_hz);
  AhrsSettings late, known;
  late.params.mag_lag_s = known.params.mag_lag_s = 0.0;  // no timing allowance in the variance either way
  known.params.mag_delay_s = c.mag_delay_s;
  const auto rms = [&](const std::vector<AhrsOutput>& o) {
    double e2 = 0.0;
    for (std::size_t i = from; i < n; ++i) e2 += std::pow(heading_error_deg(o[i].q_n_b, d.truth[i]), 2);
    return std::sqrt(e2 / double(n - from));
  };
  constexpr double kHeadingTol_deg = 0.5;
  const double rt_known = rms(run(known, d.samples)), rt_late = rms(run(late, d.samples));
  EXPECT_LT(rt_known, kHeadingTol_deg);
  EXPECT_GT(rt_late, 2.0 * rt_known);
  std::vector<AhrsOutput> sk(n), sl(n);
  smooth_ahrs(known, d.samples, sk);
  smooth_ahrs(late, d.samples, sl);
  EXPECT_LT(rms(sk), kHeadingTol_deg);
  EXPECT_GT(rms(sl), 2.0 * rms(sk));
}

TEST(Ahrs, SmoothedSigmaGrowsWhereThePassesDisagree) {
  // The field's horizontal part turned by 4 deg for the first 40 s of 80 (an anomaly of 1.5 uT across H = 21.7 uT:
  // |m| and the dip stay within their tolerances, so nothing can flag it). Forward, the heading follows it for
  // 40 s; backward, it is right there until the magnetometer pulls it over. Neither pass knows, and where they
  // disagree, so does the smoothed sigma without the consistency scaling.
  SimConfig c;
  c.duration_s = 80.0;
  const double H = c.F_uT * std::cos(c.dip_rad), turn = deg_to_rad(4.0);
  const Vec3 m_A(H * (std::cos(turn) - 1.0), H * std::sin(turn), 0.0);
  c.anomaly_n = [m_A](double t) { return t < 40.0 ? m_A : Vec3(Vec3::Zero()); };
  const auto d = simulate(c, coning);
  AhrsSettings off;
  off.params.smooth_consistency_s = 0.0;
  std::vector<AhrsOutput> sm(d.samples.size()), sm_off(d.samples.size());
  smooth_ahrs(AhrsSettings{}, d.samples, sm);
  smooth_ahrs(off, d.samples, sm_off);
  std::size_t n = 0, in2 = 0, in2_off = 0, flagged_near = 0, flagged_far = 0;
  for (std::size_t i = 500; i < sm.size(); ++i) {
    EXPECT_EQ(sm[i].q_n_b.coeffs(), sm_off[i].q_n_b.coeffs());  // the estimate is untouched
    EXPECT_GE(sm[i].heading_sigma_rad, sm_off[i].heading_sigma_rad);
    EXPECT_FALSE(sm_off[i].flags & kAhrsPassesDisagree);
    const bool flagged = (sm[i].flags & kAhrsPassesDisagree) != 0;
    // Flagged where the passes part (around 40 s), and where flagged (nu > 4), sigma was scaled.
    (std::abs(double(i) / c.rate_hz - 40.0) < 10.0 ? flagged_near : flagged_far) += flagged;
    if (flagged) {
      EXPECT_GT(sm[i].heading_sigma_rad + sm[i].inclination_sigma_rad,
                sm_off[i].heading_sigma_rad + sm_off[i].inclination_sigma_rad);
    }
    const double e = deg_to_rad(heading_error_deg(sm[i].q_n_b, d.truth[i]));
    ++n;
    in2 += e <= 2 * sm[i].heading_sigma_rad;
    in2_off += e <= 2 * sm_off[i].heading_sigma_rad;
  }
  // Around 40 s, where the passes part, more of the errors fall within 2 sigma (the rest is what both agree on:
  // an offset nothing in the data reveals).
  EXPECT_GT(in2, in2_off + n / 50);
  EXPECT_GT(flagged_near, 100u);  // at least 1 s of the 20 around the change
  EXPECT_LT(flagged_far, flagged_near);
  // Where the passes agree the scaling leaves sigma (nearly) alone: the same recording without the anomaly.
  c.anomaly_n = nullptr;
  const auto d0 = simulate(c, coning);
  std::vector<AhrsOutput> s0(d0.samples.size()), s0_off(d0.samples.size());
  smooth_ahrs(AhrsSettings{}, d0.samples, s0);
  smooth_ahrs(off, d0.samples, s0_off);
  double ratio = 0;
  std::size_t flagged0 = 0;
  for (std::size_t i = 0; i < s0.size(); ++i) {
    ratio += s0[i].heading_sigma_rad / s0_off[i].heading_sigma_rad;
    flagged0 += (s0[i].flags & kAhrsPassesDisagree) != 0;
  }
  EXPECT_LT(flagged0, s0.size() / 20);
  // Consistent passes: a normalised disagreement above 1 only by chance, over a few windows; bound 5 % on the mean.
  EXPECT_LT(ratio / double(s0.size()), 1.05);
}

TEST(Ahrs, ReversedSampleIsTheInverseStepWithTheReadingMeasuredThere) {
  // Five samples at 100 Hz; the magnetometer repeats its reading once (sample 3 = sample 2: held).
  std::vector<AhrsSample> in(5);
  for (std::size_t i = 0; i < in.size(); ++i) {
    in[i].gyr_s = Vec3(0.1 * double(i + 1), 0, 0);
    in[i].acc_s = Vec3(0, 0, -9.8 - double(i));
    in[i].mag_s = Vec3(double(i), 0, 0);
    in[i].has_mag = true;
    in[i].dt_s = 0.01 * double(i + 1);  // distinct, to see which interval is taken
  }
  in[3].mag_s = in[2].mag_s;
  // Backwards from sample 1 to 0: the forward step 0 -> 1 undone (sample 1's rate negated, its dt); sample 0's
  // accelerometer and reading.
  const AhrsSample s0 = reversed_ahrs_sample(in, 0, 0.0);
  EXPECT_EQ(s0.gyr_s, -in[1].gyr_s);
  EXPECT_EQ(s0.dt_s, in[1].dt_s);
  EXPECT_EQ(s0.acc_s, in[0].acc_s);
  EXPECT_EQ(s0.mag_s, in[0].mag_s);
  EXPECT_TRUE(s0.has_mag);
  // The last sample: its own rate, negated.
  EXPECT_EQ(reversed_ahrs_sample(in, 4, 0.0).gyr_s, -in[4].gyr_s);
  // A held reading is fused where it first appeared (sample 2), not at its repeat.
  EXPECT_TRUE(reversed_ahrs_sample(in, 2, 0.0).has_mag);
  EXPECT_FALSE(reversed_ahrs_sample(in, 3, 0.0).has_mag);
  // A 0.02 s latency: the reading measured at sample 0 arrived at the sample 0.02 s later (interval 0 -> 1 is
  // 0.02 s), the nearest one: 0.02 + 0.03 / 2 > 0.02 stops there.
  EXPECT_EQ(reversed_ahrs_sample(in, 0, 0.02).mag_s, in[1].mag_s);
  // 0.04 s: 0.02 + 0.03 = 0.05 s to sample 2 is nearer than 0.02 s to sample 1.
  EXPECT_EQ(reversed_ahrs_sample(in, 0, 0.04).mag_s, in[2].mag_s);
  // Past the end: the last reading.
  EXPECT_EQ(reversed_ahrs_sample(in, 3, 1.0).mag_s, in[4].mag_s);
}

// References changing along the recording (a route): both passes use the declination valid at each sample. The
// data are simulated with declination 0; from the middle on the smoother is told 5 deg, so its true heading there
// must be the simulated one turned by 5 deg, and before it the simulated one.
TEST(Ahrs, SmootherTakesReferenceChangesInBothPasses) {
  SimConfig c;
  c.duration_s = 60.0;
  const auto d = simulate(c, coning);
  const std::size_t n = d.samples.size(), mid = n / 2;
  const double D = deg_to_rad(5.0);
  const std::vector<AhrsReferenceChange> changes = {{0, 0.0, std::nullopt, std::nullopt},
                                                    {mid, D, std::nullopt, std::nullopt}};
  std::vector<AhrsOutput> sm(n);
  smooth_ahrs(AhrsSettings{}, d.samples, sm, changes);
  const Quat turn(Eigen::AngleAxisd(D, Vec3::UnitZ()));
  const std::size_t settle = std::size_t(10.0 * c.rate_hz);  // the magnetometer's correlation time, many times
  // 0.2 uT on a 22 uT horizontal field, averaged, and the tilt coupling: the filter tests' 0.5 deg, doubled for
  // the change's transient in the pass that meets it late.
  constexpr double kHeadingTol_deg = 1.0;
  for (std::size_t i = settle; i + settle < mid; ++i)
    ASSERT_LT(heading_error_deg(sm[i].q_n_b, d.truth[i]), kHeadingTol_deg) << i;
  for (std::size_t i = mid + settle; i + settle < n; ++i) {
    ASSERT_LT(heading_error_deg(sm[i].q_n_b, turn * d.truth[i]), kHeadingTol_deg) << i;
    ASSERT_DOUBLE_EQ(sm[i].declination_rad, D);
  }
  const std::vector<AhrsReferenceChange> unsorted = {changes[1], changes[0]};
  EXPECT_THROW(smooth_ahrs(AhrsSettings{}, d.samples, sm, unsorted), InputError);
}

TEST(Ahrs, RejectsInvalidSettings) {
  AhrsSettings s;
  s.params.gyro_noise_rad_s_sqrt_hz = -1;
  EXPECT_THROW(AhrsFilter{s}, InputError);
  s = AhrsSettings{};
  s.params.acc_tau_s = std::nan("");
  EXPECT_THROW(AhrsFilter{s}, InputError);
  s = AhrsSettings{};
  s.calibration.W = Mat3::Zero();
  EXPECT_THROW(AhrsFilter{s}, InputError);
}

TEST(Ahrs, FlagNames) {
  char buf[kMaxAhrsFlagsText];
  EXPECT_EQ(format_ahrs_flags(kAhrsRest | kAhrsMagRejected, buf), std::string("rest|mag_rejected").size());
  EXPECT_STREQ(buf, "rest|mag_rejected");
  const std::size_t n = format_ahrs_flags(0xffffffffu, buf);
  EXPECT_EQ(n, std::string_view(buf).size());
  EXPECT_LT(std::string_view(buf).size(), kMaxAhrsFlagsText);
  EXPECT_STREQ(ahrs_flag_name(kAhrsFlagCount), "");
}

}  // namespace
}  // namespace maghead
