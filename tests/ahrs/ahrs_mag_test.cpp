// The AHRS's magnetometer on synthetic recordings with known truth (ahrs_sim.hpp): environmental disturbances,
// heading-only updates, body-fixed hard iron learned and dropped (and closed again unlearned), a field that changes
// with position, latency.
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

// A learned hard-iron change d_m, uT: the magnetometer noise averaged over the rotation plus the attitude
// uncertainty times F.
constexpr double kIronTol_uT = 0.5;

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

// What a run did about a magnet: samples carrying `flag` in (t0, t1), iron_dropped events (a magnetometer
// decision's flags stay on until the next epoch's, so events, not samples), and from `after_s` on the share of
// samples with the magnetometer rejected and the largest heading error.
struct IronRun {
  std::size_t flagged = 0, dropped = 0;
  double rejected_share_after = 0.0, max_heading_after_deg = 0.0;
};
IronRun iron_run(const std::vector<AhrsOutput>& out, const SimData& d, double rate_hz, std::uint32_t flag, double t0,
                 double t1, double after_s) {
  IronRun r;
  std::size_t after = 0, rejected = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const double t = double(i) / rate_hz;
    if (t > t0 && t < t1) r.flagged += (out[i].flags & flag) != 0;
    r.dropped += (out[i].flags & kAhrsIronDropped) != 0 && (i == 0 || !(out[i - 1].flags & kAhrsIronDropped));
    if (t > after_s) {
      ++after;
      rejected += (out[i].flags & kAhrsMagRejected) != 0;
      r.max_heading_after_deg = std::max(r.max_heading_after_deg, heading_error_deg(out[i].q_n_b, d.truth[i]));
    }
  }
  r.rejected_share_after = after ? double(rejected) / double(after) : 1.0;
  return r;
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
  const IronRun r = iron_run(run(AhrsSettings{}, d.samples), d, c.rate_hz, kAhrsHardIron, 60.0, 70.0, 80.0);
  EXPECT_GT(r.flagged, 900u);  // d_m learned during the rotation (10 s at 100 Hz, nearly all flagged)
  EXPECT_EQ(r.dropped, 1u);
  // Fused again: single readings may still fail the 6 % / 4 deg checks on noise (0.2 uT on 48 uT: rarely).
  EXPECT_LT(r.rejected_share_after, 0.02);
  EXPECT_LT(r.max_heading_after_deg, 2.5);  // the bound of the learning test above
  EXPECT_TRUE(AhrsFilter(AhrsSettings{}).get_state().iron_b.isZero());
}

// A magnet brought next to the resting body and taken away again before it moves: the disturbance lasts long
// enough to open d_m (1 s), which cannot be verified or learned without turning. Once the field is back on the
// references without d_m, d_m is closed at zero and the heading fused again; left open, the magnetometer stayed
// rejected for as long as the body rested (here the last 38 s, every sample).
TEST(Ahrs, AnOpenHardIronIsClosedWhenTheFieldReturnsAtRest) {
  SimConfig c;
  c.duration_s = 90.0;
  c.bias_b = Vec3(0.002, -0.003, 0.001);
  // -8 uT on body z from 40 s to 50 s: |m| falls by about 8 sin(dip) = 7 uT, 15 % (the norm check's 6 %).
  c.iron_b = [](double t) { return t > 40.0 && t < 50.0 ? Vec3(1.0, -0.5, -8.0) : Vec3::Zero(); };
  const auto attitude = [](double t) { return coning(std::min(t, 30.0)); };  // at rest from 30 s
  const auto d = simulate(c, attitude);
  // From 52 s: 0.5 s of agreement (half of mag_iron_open_after_s) after the removal, and a margin for the epochs.
  const IronRun r = iron_run(run(AhrsSettings{}, d.samples), d, c.rate_hz, kAhrsIronUnobs, 42.0, 50.0, 52.0);
  EXPECT_GT(r.flagged, 700u);  // d_m open, and unobservable at rest, for nearly all of 42-50 s
  EXPECT_EQ(r.dropped, 1u);
  EXPECT_LT(r.rejected_share_after, 0.02);  // as the removal test above
  EXPECT_LT(r.max_heading_after_deg, 2.5);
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

// A whole IMU 20 ms late (its readings at t are the motion's at t - 20 ms) in a 1.5 rad/s turn with coning: the
// filter's attitude is then 20 ms old, off the truth by the rotation over that time, |w| tau = 1.7 deg and more. With
// gyro_delay_s set, the output is extrapolated by the last rate over tau: what is left is the rate's change over
// the extrapolation (|dw/dt| ~ 0.3 rad/s^2 here, times tau and the half sample the rate lags: 1e-4 rad) and the
// filter's own error (the 0.5 deg of the heading tests). The smoother (both passes in the gyro's time, extrapolated
// with the following interval's rate) likewise.
TEST(Ahrs, GyroLatencyIsExtrapolatedOver) {
  SimConfig c;
  c.duration_s = 40.0;
  constexpr double kDelay_s = 0.02;
  const auto motion = [](double t) {
    return quat_from_euler(0.2 * std::sin(0.5 * t), 0.15 * std::cos(0.4 * t), 1.5 * t);
  };
  const auto d = simulate(c, [&](double t) { return motion(t - kDelay_s); });
  const std::size_t n = d.samples.size(), from = std::size_t(10.0 * c.rate_hz);
  const auto rms_deg = [&](const std::vector<AhrsOutput>& o) {
    double e2 = 0.0;
    for (std::size_t i = from; i < n; ++i) {
      const double t = double(i) / c.rate_hz;
      e2 += attitude_error_n(o[i].q_n_b, motion(t).normalized()).squaredNorm();
    }
    return rad_to_deg(std::sqrt(e2 / double(n - from)));
  };
  AhrsSettings late, known;
  known.params.gyro_delay_s = kDelay_s;
  constexpr double kFilterTol_deg = 0.5;
  const double lag_deg = rad_to_deg(1.5 * kDelay_s);  // the heading rate's part of the rotation over tau
  const double rt_known = rms_deg(run(known, d.samples)), rt_late = rms_deg(run(late, d.samples));
  // Late, the error is the rotation over tau, give or take the filter's own error (which may cancel some of it).
  EXPECT_LT(rt_known, kFilterTol_deg);
  EXPECT_GT(rt_late, lag_deg - kFilterTol_deg);
  EXPECT_GT(rt_late, 10.0 * rt_known);  // measured: 0.045 against 1.70 deg
  std::vector<AhrsOutput> sk(n), sl(n);
  smooth_ahrs(known, d.samples, sk);
  smooth_ahrs(late, d.samples, sl);
  EXPECT_LT(rms_deg(sk), kFilterTol_deg);
  EXPECT_GT(rms_deg(sl), lag_deg - kFilterTol_deg);
  // Only the output moves: the filter runs in the gyro's time, so its bias and sigma are those without the delay.
  const auto a = run(known, d.samples), b = run(late, d.samples);
  EXPECT_EQ(a.back().gyro_bias_b, b.back().gyro_bias_b);
  EXPECT_EQ(a.back().heading_sigma_rad, b.back().heading_sigma_rad);
}

}  // namespace
}  // namespace maghead
