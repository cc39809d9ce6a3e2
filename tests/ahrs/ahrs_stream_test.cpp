// The AHRS as a stream and over a whole recording (ahrs_sim.hpp): causality, held and missing samples, time
// going backwards and gaps, the smoother and its reversed pass, settings and flag names.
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
