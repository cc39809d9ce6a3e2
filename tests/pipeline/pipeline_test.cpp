#include "maghead/pipeline.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <span>
#include <string>
#include <vector>

#include "maghead/error.hpp"
#include "maghead/heading.hpp"
#include "synthetic_log.hpp"

namespace maghead {
namespace {

using test::SyntheticTruth;

// Noise-free logs: the pipeline inverts the forward model exactly up to rounding; fast_trig is accurate to 1e-12
// rad and the matrix products to ~1e-14 relative, so 1e-9 rad leaves ample margin.
constexpr double kExactTol_rad = 1e-9;

// With noise, the heading error has two parts (small-angle propagation through eq. 6.6):
//   magnetometer: sigma_m / H, with H = F cos(dip) the horizontal field;
//   levelling: each tilt angle has error ~ sigma_a / g; a tilt error e moves the heading by up to e tan(dip).
double heading_sigma_rad(const SyntheticTruth& t, bool accelerometer) {
  const double H = t.field_uT * std::cos(t.dip_rad);
  const double tilt = accelerometer ? t.acc_noise / t.gravity : t.attitude_noise_rad;
  const double mag = t.mag_noise_uT / H;
  const double lev = std::sqrt(2.0) * tilt * std::tan(t.dip_rad);
  return std::hypot(mag, lev);
}
// 2000 samples of a (roughly) normal error stay within 5 sigma (p ~ 6e-7 per sample); the RMS of 2000 samples is
// within 1.2 sigma. The sigma above is an upper-bound propagation, so both checks are conservative.
constexpr double kMaxSigmas = 5.0;
constexpr double kRmsSigmas = 1.2;
constexpr std::size_t kNoisySamples = 2000;

PipelineSettings settings_for(const SyntheticTruth& t) {
  PipelineSettings s;
  s.calibration = t.calibration;
  s.axes = t.axes;
  s.declination_rad = t.declination_rad;
  return s;
}

struct ErrorStats {
  double max_rad = 0, rms_rad = 0;
};

ErrorStats run(const SyntheticTruth& t, bool accelerometer, std::size_t n, std::uint64_t seed) {
  HeadingPipeline p(settings_for(t));
  double sum2 = 0, worst = 0;
  for (const auto& s : test::make_samples(t, n, seed)) {
    const SampleResult r =
        accelerometer ? p.process(s.m_s, s.f_s) : p.process_with_attitude(s.m_s, s.roll_meas_rad, s.pitch_meas_rad);
    const double e = std::abs(heading_error_rad(r.true_heading_rad, s.attitude.yaw_rad));
    sum2 += e * e;
    worst = std::max(worst, e);
  }
  return {worst, std::sqrt(sum2 / static_cast<double>(n))};
}

class AxisMappings : public ::testing::TestWithParam<const char*> {};

TEST_P(AxisMappings, NoiseFreeRecoversTruthBothAttitudeSources) {
  SyntheticTruth t;
  t.calibration = test::example_calibration();
  t.axes = parse_sensor_axes(GetParam());
  EXPECT_LT(run(t, true, 500, 1).max_rad, kExactTol_rad);
  EXPECT_LT(run(t, false, 500, 2).max_rad, kExactTol_rad);
}

TEST_P(AxisMappings, NoisyWithinTheNoiseBound) {
  SyntheticTruth t;
  t.calibration = test::example_calibration();
  t.axes = parse_sensor_axes(GetParam());
  t.mag_noise_uT = 0.2;
  t.acc_noise = 0.02;
  t.attitude_noise_rad = deg_to_rad(0.2);
  for (bool acc : {true, false}) {
    const double sigma = heading_sigma_rad(t, acc);
    const ErrorStats e = run(t, acc, kNoisySamples, 3);
    EXPECT_LT(e.max_rad, kMaxSigmas * sigma) << (acc ? "accelerometer" : "roll/pitch");
    EXPECT_LT(e.rms_rad, kRmsSigmas * sigma) << (acc ? "accelerometer" : "roll/pitch");
  }
}

INSTANTIATE_TEST_SUITE_P(Pipeline, AxisMappings,
                         ::testing::Values("x,y,z", "x,-y,-z", "y,x,-z", "-y,-x,-z", "z,x,y", "-x,-y,z"));

// The wrong mapping gives wrong headings: the mapping matters (guards against a test that passes trivially).
TEST(Pipeline, WrongMappingIsDetectablyWrong) {
  SyntheticTruth t;
  t.axes = parse_sensor_axes("y,x,-z");
  SyntheticTruth wrong = t;
  wrong.axes = parse_sensor_axes("x,-y,-z");
  HeadingPipeline p(settings_for(wrong));
  double worst = 0;
  for (const auto& s : test::make_samples(t, 200, 4))
    worst = std::max(worst, std::abs(heading_error_rad(p.process(s.m_s, s.f_s).true_heading_rad, s.attitude.yaw_rad)));
  EXPECT_GT(worst, deg_to_rad(30.0));
}

// Agreement with the core implementation of eqs. 5.101, 6.6 and 6.7 (heading.hpp), on arbitrary vectors.
TEST(Pipeline, MatchesCoreLevellingAndHeading) {
  PipelineSettings s;
  s.declination_rad = deg_to_rad(-12.0);
  HeadingPipeline p(s);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0.0, 20.0);
  for (int i = 0; i < 1000; ++i) {
    const Vec3 m(g(rng), g(rng), g(rng)), f(g(rng), g(rng), g(rng));
    const SampleResult r = p.process(m, f);
    const RollPitch rp = level_from_specific_force(f);
    const MagneticHeading h = magnetic_heading(m, rp.roll_rad, rp.pitch_rad);
    EXPECT_NEAR(r.roll_rad, rp.roll_rad, kExactTol_rad);
    EXPECT_NEAR(r.pitch_rad, rp.pitch_rad, kExactTol_rad);
    EXPECT_NEAR(heading_error_rad(r.magnetic_heading_rad, h.heading_rad), 0.0, kExactTol_rad);
    EXPECT_NEAR(heading_error_rad(r.true_heading_rad, true_heading_rad(h.heading_rad, s.declination_rad)), 0.0,
                kExactTol_rad);
    EXPECT_NEAR(r.horizontal_field, h.horizontal, 1e-12 * m.norm());
    EXPECT_NEAR(r.field_norm, m.norm(), 1e-12 * m.norm());
    // Dip: the angle between m and the horizontal plane = asin(m . down / |m|), down = -f / |f|.
    EXPECT_NEAR(r.dip_rad, std::asin(-m.dot(f) / (m.norm() * f.norm())), 1e-8);
  }
}

TEST(Pipeline, OutputRanges) {
  HeadingPipeline p(PipelineSettings{});
  // Body upside down (f_z > 0, f_y = +0): roll is +pi, never -pi; heading in [0, 2 pi).
  const SampleResult r = p.process(Vec3(-1e-17, 0.0, 1.0), Vec3(0.0, 0.0, 9.8));
  EXPECT_EQ(r.roll_rad, kPi);
  EXPECT_GE(r.magnetic_heading_rad, 0.0);
  EXPECT_LT(r.magnetic_heading_rad, kTwoPi);
  // Zero accelerometer: roll = pitch = 0 (and the tilt flag).
  const SampleResult z = p.process(Vec3(1, 2, 3), Vec3::Zero());
  EXPECT_EQ(z.roll_rad, 0.0);
  EXPECT_EQ(z.pitch_rad, 0.0);
  EXPECT_TRUE(z.flags & kFlagTilt);
  // True heading wraps across north in both directions, for declinations given outside (-pi, pi] too.
  for (double decl_deg : {10.0, -10.0, 350.0, -370.0}) {
    PipelineSettings s;
    s.declination_rad = deg_to_rad(decl_deg);
    HeadingPipeline q(s);
    for (double psi_deg : {1.0, 359.0}) {
      const Vec3 m = dcm_body_from_nav({0.0, 0.0, deg_to_rad(psi_deg)}) * Vec3(20.0, 0.0, 40.0);
      const double th = q.process(m, Vec3(0, 0, -9.8)).true_heading_rad;
      EXPECT_NEAR(rad_to_deg(th), wrap_heading_deg(psi_deg + decl_deg), 1e-9) << decl_deg << " " << psi_deg;
      EXPECT_GE(th, 0.0);
      EXPECT_LT(th, kTwoPi);
    }
  }
}

// ---- flags: each triggers on a case built for it, and not on clean data ----

struct FlagCase {
  SyntheticTruth truth;
  PipelineSettings settings;
  std::vector<test::SyntheticSample> clean;
};

FlagCase flag_case() {
  FlagCase c;
  c.truth.mag_noise_uT = 0.1;
  c.truth.acc_noise = 0.01;
  c.settings = settings_for(c.truth);
  c.clean = test::make_samples(c.truth, 400, 9);
  return c;
}

std::uint32_t flags_after_warmup(FlagCase& c, const Vec3& m_s, const Vec3& f_s) {
  HeadingPipeline p(c.settings);
  for (const auto& s : c.clean) EXPECT_EQ(p.process(s.m_s, s.f_s).flags, 0u) << "clean sample flagged";
  return p.process(m_s, f_s).flags;
}

TEST(PipelineFlags, CleanDataUnflagged) {
  FlagCase c = flag_case();
  EXPECT_EQ(flags_after_warmup(c, c.clean[0].m_s, c.clean[0].f_s) & ~kFlagStale, 0u);
}

TEST(PipelineFlags, NormOnAParallelAnomaly) {
  FlagCase c = flag_case();
  const auto& s = c.clean[1];
  // 10 % stronger along the field direction: norm off, dip unchanged.
  const Vec3 m = s.m_s * 1.10;
  EXPECT_EQ(flags_after_warmup(c, m, s.f_s), kFlagNorm);
}

TEST(PipelineFlags, DipOnARotatedField) {
  FlagCase c = flag_case();
  const auto& s = c.clean[2];
  // Same magnitude, dip 62 -> 70 deg (8 deg > 4 deg threshold): rebuild the measurement from the truth.
  const Vec3 m_n = field_ned(c.truth.field_uT, c.truth.declination_rad, deg_to_rad(70.0));
  const Vec3 m_s = dcm_body_from_nav(s.attitude) * m_n;  // identity calibration and axes in flag_case
  EXPECT_EQ(flags_after_warmup(c, m_s, s.f_s), kFlagDip);
}

TEST(PipelineFlags, TiltOnLinearAcceleration) {
  FlagCase c = flag_case();
  const auto& s = c.clean[3];
  EXPECT_EQ(flags_after_warmup(c, s.m_s, s.f_s * 1.2) & kFlagTilt, kFlagTilt);
  EXPECT_EQ(flags_after_warmup(c, s.m_s, s.f_s * 1.02) & kFlagTilt, 0u);  // 2 % < 5 %
}

TEST(PipelineFlags, GravityUnitDetectedOrGiven) {
  FlagCase c = flag_case();
  c.truth.gravity = 1.0;  // accelerometer in g
  c.clean = test::make_samples(c.truth, 50, 10);
  HeadingPipeline p(c.settings);
  EXPECT_EQ(p.process(c.clean[0].m_s, c.clean[0].f_s).flags & kFlagTilt, 0u);
  EXPECT_EQ(p.reference_gravity(), 1.0);
  c.settings.reference.gravity = 9.80665;  // wrong unit given: every sample is "tilted"
  HeadingPipeline q(c.settings);
  EXPECT_TRUE(q.process(c.clean[0].m_s, c.clean[0].f_s).flags & kFlagTilt);
}

TEST(PipelineFlags, WeakHorizontalField) {
  FlagCase c = flag_case();
  c.settings.reference.field_norm = c.truth.field_uT;
  c.settings.reference.dip_rad = deg_to_rad(88.0);
  HeadingPipeline p(c.settings);
  const auto& s = c.clean[4];
  const Vec3 m_s = dcm_body_from_nav(s.attitude) * field_ned(c.truth.field_uT, 0.0, deg_to_rad(88.0));
  EXPECT_EQ(p.process(m_s, s.f_s).flags, kFlagWeakH);  // H / F = cos 88 deg = 0.035 < 0.15
}

TEST(PipelineFlags, StaleOnARepeatedMagnetometer) {
  FlagCase c = flag_case();
  HeadingPipeline p(c.settings);
  EXPECT_EQ(p.process(c.clean[0].m_s, c.clean[0].f_s).flags & kFlagStale, 0u);
  EXPECT_EQ(p.process(c.clean[0].m_s, c.clean[1].f_s).flags & kFlagStale, kFlagStale);
  p.forget_previous();
  EXPECT_EQ(p.process(c.clean[0].m_s, c.clean[1].f_s).flags & kFlagStale, 0u);
}

TEST(PipelineFlags, RunningReferenceIsNotDraggedByADisturbance) {
  FlagCase c = flag_case();
  HeadingPipeline p(c.settings);
  for (const auto& s : c.clean) p.process(s.m_s, s.f_s);
  const double ref = p.reference_field_norm();
  EXPECT_NEAR(ref, c.truth.field_uT, 0.01 * c.truth.field_uT);  // mean of 200 noisy norms
  // 10^4 disturbed samples (+20 %): all flagged, and the reference does not follow them.
  std::size_t flagged = 0;
  for (int i = 0; i < 10000; ++i) {
    const auto& s = c.clean[static_cast<std::size_t>(i) % c.clean.size()];
    flagged += (p.process(s.m_s * 1.2 + Vec3(1e-9 * i, 0, 0), s.f_s).flags & kFlagNorm) ? 1 : 0;
  }
  EXPECT_EQ(flagged, 10000u);
  EXPECT_NEAR(p.reference_field_norm(), ref, 1e-9 * ref);
}

TEST(PipelineFlags, FormatNames) {
  char buf[kMaxFlagsText];
  EXPECT_EQ(std::string(buf, format_flags(0, buf)), "");
  EXPECT_EQ(std::string(buf, format_flags(kFlagNorm | kFlagStale, buf)), "norm|stale");
  const std::uint32_t all = (1u << kFlagCount) - 1;
  EXPECT_EQ(std::string(buf, format_flags(all, buf)), "norm|dip|tilt|weak_h|stale|bad_row");
  EXPECT_STREQ(flag_name(3), "weak_h");
}

// ---- the span (block) path against the single-sample path ----

// The block loops may use fused multiply-adds (the AVX-512 version): a few roundings of 1e-16 relative each, so
// 1e-13 rad on the angles and 1e-13 relative on the norms, far below the 1e-11 rad of the fast trigonometry.
constexpr double kPathTol = 1e-13;

// A log that exercises every branch of the ordered stage: noise (flags now and then), disturbed stretches (norm
// and dip flags, references not tracked), held magnetometer rows (stale), and a length that ends mid-block.
std::vector<test::SyntheticSample> mixed_log(const SyntheticTruth& t, std::size_t n) {
  auto samples = test::make_samples(t, n, 99);
  for (std::size_t i = 0; i < n; ++i) {
    if (i % 97 == 5 && i > 0) samples[i].m_s = samples[i - 1].m_s;              // held value
    if (i % 500 > 430) samples[i].m_s = 1.15 * samples[i].m_s + Vec3(3, 0, 0);  // disturbance
  }
  return samples;
}

void expect_same(const SampleResult& a, const SampleResult& b, std::size_t i) {
  EXPECT_NEAR(a.roll_rad, b.roll_rad, kPathTol) << i;
  EXPECT_NEAR(a.pitch_rad, b.pitch_rad, kPathTol) << i;
  EXPECT_NEAR(heading_error_rad(a.magnetic_heading_rad, b.magnetic_heading_rad), 0.0, kPathTol) << i;
  EXPECT_NEAR(heading_error_rad(a.true_heading_rad, b.true_heading_rad), 0.0, kPathTol) << i;
  EXPECT_EQ(a.declination_rad, b.declination_rad) << i;
  EXPECT_NEAR(a.field_norm, b.field_norm, kPathTol * b.field_norm) << i;
  EXPECT_NEAR(a.horizontal_field, b.horizontal_field, kPathTol * b.field_norm) << i;
  EXPECT_NEAR(a.dip_rad, b.dip_rad, kPathTol) << i;
  EXPECT_EQ(a.flags, b.flags) << i;
}

class SpanPath : public ::testing::TestWithParam<int> {};  // 0: running references, 1: given references

TEST_P(SpanPath, SameResultsAsOneByOneInAnyChunking) {
  SyntheticTruth t;
  t.calibration = test::example_calibration();
  t.axes = parse_sensor_axes("y,x,-z");
  t.mag_noise_uT = 0.3;
  t.acc_noise = 0.05;
  t.attitude_noise_rad = 1e-3;
  PipelineSettings settings = settings_for(t);
  settings.reference.warmup_samples = 150;  // not a multiple of the block or the check epoch
  settings.reference.tracking_rate = 1e-4;  // a visible tracking, so that its timing matters
  if (GetParam() == 1) {
    settings.reference.field_norm = t.field_uT;
    settings.reference.dip_rad = t.dip_rad;
  }
  const std::size_t n = 3001;
  const auto log = mixed_log(t, n);
  std::vector<Vec3> m, f;
  std::vector<double> roll, pitch;
  for (const auto& s : log) {
    m.push_back(s.m_s);
    f.push_back(s.f_s);
    roll.push_back(s.roll_meas_rad);
    pitch.push_back(s.pitch_meas_rad);
  }
  for (const bool accelerometer : {true, false}) {
    HeadingPipeline single(settings);
    std::vector<SampleResult> expected;
    for (std::size_t i = 0; i < n; ++i)
      expected.push_back(accelerometer ? single.process(m[i], f[i])
                                       : single.process_with_attitude(m[i], roll[i], pitch[i]));
    std::size_t flagged = 0;
    for (const auto& r : expected) flagged += r.flags != 0;
    EXPECT_GT(flagged, n / 20);  // the log does exercise the flags
    for (const std::size_t chunk : {std::size_t{1}, std::size_t{7}, std::size_t{64}, std::size_t{100}, n}) {
      HeadingPipeline blocks(settings);
      std::vector<SampleResult> got(n);
      for (std::size_t i = 0; i < n; i += chunk) {
        const std::size_t len = std::min(chunk, n - i);
        const std::span<SampleResult> out(got.data() + i, len);
        const std::size_t done =
            accelerometer ? blocks.process(std::span(m).subspan(i, len), std::span(f).subspan(i, len), out)
                          : blocks.process_with_attitude(std::span(m).subspan(i, len), std::span(roll).subspan(i, len),
                                                         std::span(pitch).subspan(i, len), out);
        ASSERT_EQ(done, len);
      }
      for (std::size_t i = 0; i < n; ++i) expect_same(got[i], expected[i], i);
      EXPECT_NEAR(blocks.reference_field_norm(), single.reference_field_norm(), 1e-9 * t.field_uT) << chunk;
      EXPECT_NEAR(blocks.reference_dip_rad(), single.reference_dip_rad(), 1e-9) << chunk;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Pipeline, SpanPath, ::testing::Values(0, 1));

TEST(Pipeline, SpanProcessesTheShortestLength) {
  HeadingPipeline p(PipelineSettings{});
  std::vector<Vec3> m(10, Vec3(20, 0, 40)), f(7, Vec3(0, 0, -9.8));
  std::vector<SampleResult> out(9);
  EXPECT_EQ(p.process(m, f, out), 7u);
  EXPECT_EQ(p.process(std::span<const Vec3>(), f, out), 0u);
}

TEST(Pipeline, HugeGivenAnglesAreReducedNotGarbage) {
  // |angle| >= 1e5 rad leaves the fast reduction; the block path reduces with libm first.
  HeadingPipeline single(PipelineSettings{}), blocks(PipelineSettings{});
  const double big = 1e6 * kTwoPi + 0.3;  // = 0.3 rad roll, to the precision of 2 pi * 1e6
  const Vec3 m(20, 5, 40);
  const SampleResult a = single.process_with_attitude(m, big, 0.1);
  std::vector<double> roll{big, 0.3}, pitch{0.1, 0.1};
  std::vector<Vec3> ms{m, m};
  std::vector<SampleResult> out(2);
  blocks.process_with_attitude(ms, roll, pitch, out);
  EXPECT_EQ(out[0].roll_rad, big);  // reported as given
  EXPECT_NEAR(heading_error_rad(out[0].true_heading_rad, a.true_heading_rad), 0.0, 1e-12);
  // big holds 2 pi 1e6 + 0.3 to half an ulp (4.7e-10) plus 1e6 times the rounding of 2 pi (2.4e-10); a roll
  // error moves this heading by about twice as much: 5e-9 rad.
  EXPECT_NEAR(heading_error_rad(out[0].true_heading_rad, out[1].true_heading_rad), 0.0, 5e-9);
}

TEST(PipelineSettingsCheck, RejectsBadSettings) {
  PipelineSettings s;
  s.thresholds.norm_tol = -1;
  EXPECT_THROW(HeadingPipeline{s}, InputError);
  s = PipelineSettings{};
  s.calibration.W = Mat3::Zero();
  EXPECT_THROW(HeadingPipeline{s}, InputError);
  s = PipelineSettings{};
  s.reference.dip_rad = 2.0;
  EXPECT_THROW(HeadingPipeline{s}, InputError);
  s = PipelineSettings{};
  s.declination_rad = std::nan("");
  EXPECT_THROW(HeadingPipeline{s}, InputError);
}

}  // namespace
}  // namespace maghead
