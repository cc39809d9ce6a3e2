// The pipeline on extreme and degenerate input (issues 14 item 1 and 15 item 4): any finite magnitude gives the
// angles of the truth, zero vectors are flagged and not headed, and rows that carry no information (zeros while a
// sensor boots, a non-finite or tiny row) neither set the gravity unit nor poison the running references.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "maghead/conventions.hpp"
#include "maghead/csv.hpp"
#include "maghead/heading.hpp"
#include "maghead/pipeline.hpp"
#include "synthetic_log.hpp"
#include "test_support.hpp"

namespace maghead {
namespace {

using test::SyntheticSample;
using test::SyntheticTruth;

// Noise-free samples: the angles are scale invariant, so a scaled sample must give the truth's angles to the
// accuracy of the unscaled path (fast_trig 1e-11 rad, libm atan2 on the careful path ~1e-16): 1e-9 rad is ample.
constexpr double kExactTol_rad = 1e-9;
// The norm scales exactly by the power of ten applied (to rounding of the scaling multiplications): 1e-12 relative.
constexpr double kNormRelTol = 1e-12;

std::vector<SampleResult> run_span(HeadingPipeline& p, const std::vector<Vec3>& m, const std::vector<Vec3>& f) {
  std::vector<SampleResult> out(m.size());
  p.process(m, f, out);
  return out;
}

TEST(PipelineRobust, AnyFiniteScaleGivesTheTruthsAngles) {
  SyntheticTruth t;
  const auto samples = test::make_samples(t, 300, 11);
  for (double scale : {1e-300, 1e-200, 1e-160, 1e-145, 1e145, 1e160, 1e200, 1e300}) {
    PipelineSettings s;
    s.declination_rad = t.declination_rad;
    s.reference.field_norm = t.field_uT * scale;
    s.reference.gravity = t.gravity * scale;
    s.reference.dip_rad = t.dip_rad;
    std::vector<Vec3> m, f;
    for (const auto& x : samples) {
      m.push_back(x.m_s * scale);
      f.push_back(x.f_s * scale);
    }
    HeadingPipeline span(s), single(s);
    const auto out = run_span(span, m, f);
    for (std::size_t i = 0; i < samples.size(); ++i) {
      for (const SampleResult& r : {out[i], single.process(m[i], f[i])}) {
        ASSERT_LT(std::abs(heading_error_rad(r.true_heading_rad, samples[i].attitude.yaw_rad)), kExactTol_rad)
            << "scale " << scale << " sample " << i;
        EXPECT_NEAR(r.roll_rad, samples[i].attitude.roll_rad, kExactTol_rad);
        EXPECT_NEAR(r.pitch_rad, samples[i].attitude.pitch_rad, kExactTol_rad);
        EXPECT_NEAR(r.dip_rad, t.dip_rad, kExactTol_rad);
        EXPECT_NEAR(r.field_norm / scale, t.field_uT, kNormRelTol * t.field_uT);
        EXPECT_EQ(r.flags & ~kFlagStale, 0u) << "scale " << scale << " sample " << i;
      }
    }
  }
}

TEST(PipelineRobust, TinyOrHugeFieldWithGivenAttitudeGivesTheTruthsAngles) {
  SyntheticTruth t;
  const auto samples = test::make_samples(t, 200, 12);
  for (double scale : {1e-300, 1e-160, 1e160, 1e300}) {
    PipelineSettings s;
    s.declination_rad = t.declination_rad;
    HeadingPipeline span(s), single(s);
    std::vector<Vec3> m;
    std::vector<double> roll, pitch;
    for (const auto& x : samples) {
      m.push_back(x.m_s * scale);
      roll.push_back(x.roll_meas_rad);
      pitch.push_back(x.pitch_meas_rad);
    }
    std::vector<SampleResult> out(m.size());
    span.process_with_attitude(m, roll, pitch, out);
    for (std::size_t i = 0; i < samples.size(); ++i)
      for (const SampleResult& r : {out[i], single.process_with_attitude(m[i], roll[i], pitch[i])}) {
        ASSERT_LT(std::abs(heading_error_rad(r.true_heading_rad, samples[i].attitude.yaw_rad)), kExactTol_rad)
            << "scale " << scale << " sample " << i;
        EXPECT_NEAR(r.dip_rad, t.dip_rad, kExactTol_rad);
      }
  }
}

TEST(PipelineRobust, ZeroFieldIsFlaggedAndHasNoHeading) {
  SyntheticTruth t;
  const auto samples = test::make_samples(t, 100, 13);
  PipelineSettings s;
  s.declination_rad = t.declination_rad;
  HeadingPipeline span(s), single(s);
  std::vector<Vec3> m, f;
  for (const auto& x : samples) {
    m.push_back(x.m_s);
    f.push_back(x.f_s);
  }
  m[70] = Vec3::Zero();  // after the first block's warm-up samples too: both the warm-up and the settled checks
  m[3] = Vec3::Zero();
  const auto out = run_span(span, m, f);
  for (std::size_t i = 0; i < m.size(); ++i) {
    const SampleResult one = single.process(m[i], f[i]);
    for (const SampleResult& r : {out[i], one}) {
      if (i == 3 || i == 70) {
        EXPECT_TRUE(std::isnan(r.true_heading_rad)) << i;
        EXPECT_TRUE(std::isnan(r.magnetic_heading_rad)) << i;
        EXPECT_TRUE(std::isnan(r.dip_rad)) << i;
        EXPECT_EQ(r.field_norm, 0.0);
        EXPECT_EQ(r.horizontal_field, 0.0);
        EXPECT_EQ(r.flags & (kFlagNorm | kFlagWeakH | kFlagDip), kFlagNorm | kFlagWeakH | kFlagDip) << i;
      } else {
        EXPECT_LT(std::abs(heading_error_rad(r.true_heading_rad, samples[i].attitude.yaw_rad)), kExactTol_rad);
        EXPECT_EQ(r.flags, 0u) << i;
      }
    }
  }
  EXPECT_NEAR(span.reference_field_norm(), t.field_uT, kNormRelTol * t.field_uT);
  EXPECT_NEAR(span.reference_dip_rad(), t.dip_rad, kExactTol_rad);
}

// Issue 14 item 1: five all-zero rows before a log (a sensor booting) must not decide the gravity unit.
TEST(PipelineRobust, ZeroRowsBeforeALogLeaveItsTiltFlagsUnchanged) {
  for (double gravity : {9.80665, 1.0}) {  // data in m/s^2 and in g
    SyntheticTruth t;
    t.gravity = gravity;
    t.acc_noise = 0.03 * gravity;  // some samples beyond the 5 % tilt threshold, most within
    t.mag_noise_uT = 0.2;
    const auto samples = test::make_samples(t, 2000, 14);
    std::vector<Vec3> m, f, m0(5, Vec3::Zero()), f0(5, Vec3::Zero());
    for (const auto& x : samples) {
      m.push_back(x.m_s);
      f.push_back(x.f_s);
    }
    m0.insert(m0.end(), m.begin(), m.end());
    f0.insert(f0.end(), f.begin(), f.end());
    HeadingPipeline plain{PipelineSettings{}}, prefixed{PipelineSettings{}};
    const auto a = run_span(plain, m, f);
    const auto b = run_span(prefixed, m0, f0);
    EXPECT_EQ(plain.reference_gravity(), gravity);
    EXPECT_EQ(prefixed.reference_gravity(), gravity);
    std::size_t tilted = 0;
    for (std::size_t i = 0; i < 5; ++i) {
      EXPECT_EQ(b[i].flags & (kFlagTilt | kFlagNorm | kFlagWeakH), kFlagTilt | kFlagNorm | kFlagWeakH) << i;
      EXPECT_TRUE(std::isnan(b[i].true_heading_rad));
    }
    for (std::size_t i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a[i].flags & kFlagTilt, b[i + 5].flags & kFlagTilt) << "gravity " << gravity << " row " << i;
      tilted += (a[i].flags & kFlagTilt) != 0;
    }
    EXPECT_GT(tilted, 0u);  // the comparison is not vacuous
    EXPECT_LT(tilted, a.size() / 2);
    // And the single-sample path agrees.
    HeadingPipeline one{PipelineSettings{}};
    for (std::size_t i = 0; i < m0.size(); ++i) {
      const SampleResult r = one.process(m0[i], f0[i]);
      ASSERT_EQ(r.flags & kFlagTilt, b[i].flags & kFlagTilt) << i;
    }
  }
}

TEST(PipelineRobust, GravityIsUnknownUntilAPlausibleNorm) {
  SyntheticTruth t;
  const auto samples = test::make_samples(t, 10, 15);
  HeadingPipeline p{PipelineSettings{}};
  // 3 is 3 g or 0.31 g: plausible in neither unit.
  for (const Vec3& f : {Vec3(0, 0, 0), Vec3(0, 0, -3.0), Vec3(0, 0, -1e-200)}) {
    EXPECT_NE(p.process(samples[0].m_s, f).flags & kFlagTilt, 0u);
    EXPECT_EQ(p.reference_gravity(), 0.0);
  }
  EXPECT_EQ(p.process(samples[1].m_s, samples[1].f_s).flags & kFlagTilt, 0u);
  EXPECT_EQ(p.reference_gravity(), 9.80665);
}

// Issue 15 item 4: one row among the first 200 (the warm-up) that is not finite, or tiny, must not poison the
// running references.
TEST(PipelineRobust, ANonFiniteOrTinyRowInTheWarmUpDoesNotPoisonTheReferences) {
  SyntheticTruth t;
  const auto samples = test::make_samples(t, 1001, 16);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int kind = 0; kind < 2; ++kind) {
    std::vector<Vec3> m, f;
    for (const auto& x : samples) {
      m.push_back(x.m_s);
      f.push_back(x.f_s);
    }
    // Tiny: the truth scaled by 1e-160 (its dip is the truth's; it is flagged norm); NaN: no angles at all.
    m[100] = kind == 0 ? Vec3(m[100] * 1e-160) : Vec3(nan, m[100].y(), m[100].z());
    HeadingPipeline p{PipelineSettings{}};
    const auto out = run_span(p, m, f);
    std::size_t flagged = 0;
    for (std::size_t i = 0; i < out.size(); ++i) flagged += i != 100 && out[i].flags != 0;
    EXPECT_EQ(flagged, 0u) << "kind " << kind;
    EXPECT_NE(out[100].flags & kFlagNorm, 0u);
    EXPECT_NEAR(p.reference_dip_rad(), t.dip_rad, kExactTol_rad) << "kind " << kind;
  }
}

}  // namespace
}  // namespace maghead

// The CLI on the same cases: no NaN or inf printed, zero rows flagged with empty heading cells, tiny rows headed.

namespace maghead {
namespace {

std::vector<std::vector<std::string>> csv_rows(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::size_t b = 0;
    for (std::size_t e; (e = line.find(',', b)) != std::string::npos; b = e + 1) f.push_back(line.substr(b, e - b));
    f.push_back(line.substr(b));
    rows.push_back(f);
  }
  return rows;
}

TEST(CliHeadingRobust, ZeroAndTinyRowsPrintNoNonFiniteValues) {
  SyntheticTruth t;
  const auto samples = test::make_samples(t, 300, 21);
  std::string csv = "mx,my,mz,ax,ay,az\n";
  for (int i = 0; i < 5; ++i) csv += "0,0,0,0,0,0\n";  // a sensor booting
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const auto& s = samples[i];
    const double k = i == 150 ? 1e-160 : 1.0;  // one tiny magnetometer row among the first 200
    csv += fmt::format("{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}\n", k * s.m_s.x(), k * s.m_s.y(), k * s.m_s.z(),
                       s.f_s.x(), s.f_s.y(), s.f_s.z());
  }
  const test::TempFile f(csv, "log.csv");
  const auto r = test::run_cli({"heading", "--input", f.path(), "--declination-deg", "7.5"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.find("nan"), std::string::npos);
  EXPECT_EQ(r.out.find("inf"), std::string::npos);
  const auto rows = csv_rows(r.out);
  ASSERT_EQ(rows.size(), 1 + 5 + samples.size());
  EXPECT_EQ(rows[0][3], "true_heading_deg");
  EXPECT_EQ(rows[0][8], "flags");
  for (std::size_t i = 1; i <= 5; ++i) {
    EXPECT_EQ(rows[i][2], "") << i;  // magnetic heading
    EXPECT_EQ(rows[i][3], "") << i;  // true heading
    EXPECT_EQ(rows[i][7], "") << i;  // dip
    EXPECT_NE(rows[i][8].find("weak_h"), std::string::npos) << rows[i][8];
    EXPECT_NE(rows[i][8].find("tilt"), std::string::npos) << rows[i][8];
  }
  // Printed with 6 decimals: 0.5e-6 deg of rounding on top of the exact computation.
  constexpr double kPrintedTol_deg = 1e-6;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const auto& row = rows[6 + i];
    double heading = 0;
    ASSERT_EQ(parse_number(row[3], heading), NumberStatus::ok) << i << ": " << row[3];
    EXPECT_LT(std::abs(rad_to_deg(heading_error_rad(deg_to_rad(heading), samples[i].attitude.yaw_rad))),
              kPrintedTol_deg)
        << i;
    if (i == 150) {
      EXPECT_NE(row[8].find("norm"), std::string::npos) << row[8];
    } else {
      EXPECT_EQ(row[8], "") << i;  // neither tilt (the zeros did not set g = 1) nor dip (no poisoned reference)
    }
  }
}

}  // namespace
}  // namespace maghead
