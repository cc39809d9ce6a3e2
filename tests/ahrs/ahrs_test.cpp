// The AHRS on synthetic recordings with known truth (ahrs_sim.hpp): convergence, gyro bias, the accelerometer
// through linear acceleration, covariance consistency.
#include "maghead/ahrs.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "ahrs_sim.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"

namespace maghead {
namespace {

using namespace test;  // ahrs_sim.hpp: the simulator, run(), the error measures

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

// A magnetometer chip with axes of its own (the MPU-9250's, sensor x, y, z = its y, x, -z): with mag_axes the
// filter gives the sensor-axes run's output exactly (the mapping is folded into the calibration matrix as 0 and
// +/-1). A calibration stays in the chip's axes: the sensor-axes calibration (b_s, W_s) is (C b_m, C W_m C^T)
// there, the same correction up to the rounding of W^-1 (1e-15 relative), far below the bound derived from it.
TEST(Ahrs, MagAxesMapsAChipsReadingsAndItsCalibration) {
  SimConfig c;
  c.duration_s = 30.0;
  const auto d = simulate(c, coning);
  const MagAxes axes = parse_mag_axes("y,x,-z");
  const Mat3 C = axes.C_s_m;
  std::vector<AhrsSample> chip = d.samples;
  for (auto& s : chip) s.mag_s = C.transpose() * s.mag_s;
  AhrsSettings mapped;
  mapped.mag_axes = axes;
  const auto base = run(AhrsSettings{}, d.samples), got = run(mapped, chip);
  ASSERT_EQ(base.size(), got.size());
  for (std::size_t i = 0; i < base.size(); ++i) {
    ASSERT_EQ(got[i].q_n_b.coeffs(), base[i].q_n_b.coeffs()) << i;
    ASSERT_EQ(got[i].heading_sigma_rad, base[i].heading_sigma_rad) << i;
  }
  // With hard and soft iron: raw chip readings m = b_m + W_m m_true,chip.
  const Vec3 b_m(4.0, -2.0, 1.5);
  Mat3 W_m;
  W_m << 1.03, 0.01, -0.02, 0.01, 0.98, 0.015, -0.02, 0.015, 1.01;
  std::vector<AhrsSample> raw_chip = chip, raw_s = d.samples;
  for (std::size_t i = 0; i < chip.size(); ++i) {
    raw_chip[i].mag_s = b_m + W_m * chip[i].mag_s;
    raw_s[i].mag_s = C * raw_chip[i].mag_s;
  }
  AhrsSettings in_chip = mapped, in_sensor;
  in_chip.calibration.hard_iron_s = b_m;
  in_chip.calibration.W = W_m;
  in_sensor.calibration.hard_iron_s = C * b_m;
  in_sensor.calibration.W = C * W_m * C.transpose();
  const auto a = run(in_chip, raw_chip), b = run(in_sensor, raw_s);
  constexpr double kRoundingTol_rad = 1e-9;  // 1e-15 relative per sample, through a stable filter over 3000 samples
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_LT(a[i].q_n_b.angularDistance(b[i].q_n_b), kRoundingTol_rad) << i;
  // A mapping that is not one between axes is refused at construction.
  AhrsSettings bad;
  bad.mag_axes.C_s_m = 0.5 * Mat3::Identity();
  EXPECT_THROW(AhrsFilter f(bad), InputError);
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

}  // namespace
}  // namespace maghead
