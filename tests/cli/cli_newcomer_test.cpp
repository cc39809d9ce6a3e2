// Issue 14 (what a newcomer trips over), the CLI parts: plausibility hints (item 8), batch `field` defaults and
// uncertainty columns (item 9), and the smaller items of 10 (unique pass-through names, command suggestions, the
// positional input, option names in range errors, OS reasons, directories, flagged_rows without stale).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "hints.hpp"
#include "maghead/axes.hpp"
#include "maghead/conventions.hpp"
#include "maghead/geomag.hpp"
#include "maghead/plausibility.hpp"
#include "synthetic_log.hpp"
#include "test_support.hpp"

namespace maghead {
namespace {

using test::run_cli;
using test::SyntheticTruth;
using test::TempFile;

std::string fmt17(double x) {
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
}

// mx,my,mz (times `m_scale`), ax,ay,az (times `f_sign`), truth = the true heading, deg.
std::string make_csv(const std::vector<test::SyntheticSample>& samples, double m_scale = 1.0, double f_sign = 1.0) {
  std::string csv = "mx,my,mz,ax,ay,az,truth\n";
  for (const auto& s : samples)
    csv += fmt17(m_scale * s.m_s.x()) + "," + fmt17(m_scale * s.m_s.y()) + "," + fmt17(m_scale * s.m_s.z()) + "," +
           fmt17(f_sign * s.f_s.x()) + "," + fmt17(f_sign * s.f_s.y()) + "," + fmt17(f_sign * s.f_s.z()) + "," +
           fmt17(rad_to_deg(s.attitude.yaw_rad)) + "\n";
  return csv;
}

std::vector<std::string> split(const std::string& line) { return test::split_csv_line(line); }

std::vector<std::vector<std::string>> rows_of(const std::string& csv) {
  std::vector<std::vector<std::string>> rows;
  std::stringstream ss(csv);
  for (std::string l; std::getline(ss, l);) rows.push_back(split(l));
  return rows;
}

std::size_t col(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return i;
  ADD_FAILURE() << "no column " << name;
  return 0;
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

// A site in the northern hemisphere and its field from the model (the synthetic truth is built on it, so the
// dip the model predicts is the truth's).
constexpr double kLat = 48.1, kLon = 11.6;
const char* const kDate = "2026.0";
SyntheticTruth site_truth() {
  const auto l = geomag::lookup("wmm2025", kLat, kLon, 0.0, kDate, false, "test");
  SyntheticTruth t;
  t.field_uT = l.point.F_nT / 1000.0;
  t.declination_rad = deg_to_rad(l.point.D_deg);
  t.dip_rad = deg_to_rad(l.point.I_deg);
  return t;
}
std::vector<std::string> site_args() { return {"--lat", fmt17(kLat), "--lon", fmt17(kLon), "--date", kDate}; }

std::vector<std::string> heading_args(const std::string& input, std::vector<std::string> extra) {
  std::vector<std::string> a = {"heading", "--input", input};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

// ---- item 8: plausibility hints ----

TEST(CliHints, NoHintForConsistentData) {
  const SyntheticTruth t = site_truth();
  TempFile in(make_csv(test::make_samples(t, 200, 1)), "log.csv");
  const auto r = run_cli(heading_args(in.path(), site_args()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("hint"), std::string::npos) << r.err;
}

TEST(CliHints, NanoteslaDataWithMicroteslaCalibrationGetsOneHintAndUnchangedResults) {
  SyntheticTruth t;  // 50 uT
  const auto samples = test::make_samples(t, 200, 2);
  TempFile nT(make_csv(samples, 1000.0), "nT.csv");
  TempFile cal(R"({"hard_iron": [0, 0, 0], "soft_iron": [[1,0,0],[0,1,0],[0,0,1]], "field_magnitude": 50})",
               "cal.json");
  const auto r = run_cli(heading_args(nT.path(), {"--calibration", cal.path(), "--json-summary"}));
  ASSERT_EQ(r.code, 0) << r.err;  // a hint never changes the exit code
  EXPECT_EQ(count(r.err, "maghead: hint: "), 1u) << r.err;
  EXPECT_NE(r.err.find("~1000x the calibration's field_magnitude"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("nT"), std::string::npos) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["flags"]["norm"], 200);  // the result is what it was: every row flagged norm
  // The reverse (uT data, a reference given in nT) and the consistent case.
  TempFile uT(make_csv(samples), "uT.csv");
  const auto rev = run_cli(heading_args(uT.path(), {"--field-norm", "50000"}));
  EXPECT_NE(rev.err.find("~1/1000 of --field-norm"), std::string::npos) << rev.err;
  const auto ok = run_cli(heading_args(uT.path(), {"--calibration", cal.path()}));
  ASSERT_EQ(ok.code, 0) << ok.err;
  EXPECT_EQ(ok.err.find("hint"), std::string::npos) << ok.err;
}

TEST(CliHints, GravityInsteadOfSpecificForceIsToldByTheDipSign) {
  SyntheticTruth t = site_truth();
  TempFile in(make_csv(test::make_samples(t, 200, 3), 1.0, -1.0), "log.csv");  // the accelerometer reports +g
  const auto r = run_cli(heading_args(in.path(), site_args()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(count(r.err, "maghead: hint: "), 1u) << r.err;
  EXPECT_NE(r.err.find("report gravity instead of specific force"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("negate ax,ay,az"), std::string::npos) << r.err;
  // Negating the accelerometer as advised gives the truth's heading back (and no hint).
  TempFile fixed(make_csv(test::make_samples(t, 200, 3)), "fixed.csv");
  const auto f = run_cli(heading_args(fixed.path(), site_args()));
  EXPECT_EQ(f.err.find("hint"), std::string::npos) << f.err;
}

// A board mounted z-up (x forward, so y left): the sensor axes are x,-y,-z of the body. Run without
// --sensor-axes, maghead suggests the value; run with it, the heading is the truth's.
TEST(CliHints, ZUpBoardGetsTheSensorAxesValueThatRecoversTheTruth) {
  SyntheticTruth t = site_truth();
  t.axes = parse_sensor_axes("x,-y,-z");
  TempFile in(make_csv(test::make_samples(t, 200, 4)), "log.csv");
  const auto r = run_cli(heading_args(in.path(), site_args()));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(count(r.err, "maghead: hint: "), 1u) << r.err;
  EXPECT_NE(r.err.find("dip of the right sign: a board mounted z-up needs --sensor-axes x,-y,-z"), std::string::npos)
      << r.err;
  auto args = site_args();
  args.insert(args.end(), {"--sensor-axes", "x,-y,-z"});
  const auto ok = run_cli(heading_args(in.path(), args));
  ASSERT_EQ(ok.code, 0) << ok.err;
  EXPECT_EQ(ok.err.find("hint"), std::string::npos) << ok.err;
  const auto rows = rows_of(ok.out);
  const std::size_t th = col(rows[0], "true_heading_deg"), tr = col(rows[0], "truth");
  // 6 printed decimals and 17-digit inputs: the noise-free truth to rounding, with margin.
  constexpr double kPrintedTol_deg = 1e-5;
  for (std::size_t i = 1; i < rows.size(); ++i)
    EXPECT_NEAR(wrap_difference_deg(std::stod(rows[i][th]) - std::stod(rows[i][tr])), 0.0, kPrintedTol_deg);
  // Without the site, both causes are named.
  const auto nosite = run_cli(heading_args(in.path(), {}));
  EXPECT_NE(nosite.err.find("--sensor-axes x,-y,-z"), std::string::npos) << nosite.err;
  EXPECT_NE(nosite.err.find("gravity instead of specific force"), std::string::npos) << nosite.err;
}

TEST(CliHints, SuggestedAxesComposeWithTheGivenOnes) {
  EXPECT_EQ(flipped_about_x("x,y,z"), "x,-y,-z");
  EXPECT_EQ(flipped_about_x("y,x,-z"), "y,-x,z");
  EXPECT_EQ(flipped_about_x("x,-y,-z"), "x,y,z");
  // The composition is the board turned over about forward: parse("y,x,-z") then 180 deg about x.
  const Mat3 flip = (Mat3() << 1, 0, 0, 0, -1, 0, 0, 0, -1).finished();
  const Mat3 expected = flip * parse_sensor_axes("y,x,-z").C_b_s;
  EXPECT_TRUE(parse_sensor_axes(flipped_about_x("y,x,-z")).C_b_s.isApprox(expected));
}

// The dip check's subsample: every stride-th sample, the stride doubling when kMaxSamples are kept, so that a long
// run is sampled evenly (20000 samples: every 4th, 5000 kept) and the hint still names a chip's axes from it.
TEST(CliHints, DipEvidenceKeepsAnEvenSubsampleAndNamesAChipsAxes) {
  cli::DipEvidence e;
  const Vec3 m_n(20.0, 1.0, 44.0);  // a 64 deg dip
  const Mat3 C_m_s = parse_mag_axes("y,x,-z").C_s_m.transpose();
  std::mt19937 rng(5);
  std::normal_distribution<double> g;
  for (int i = 0; i < 20000; ++i) {
    const Mat3 C_b_n = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized().toRotationMatrix();
    e.add(C_m_s * (C_b_n * m_n), C_b_n * Vec3(0.0, 0.0, -9.81));
  }
  EXPECT_EQ(e.kept(), 5000u);
  const auto hint = e.hint(MagCalibration{}, parse_mag_axes("x,y,z"));
  ASSERT_TRUE(hint.has_value());
  EXPECT_NE(hint->find("give --mag-axes y,x,-z"), std::string::npos) << *hint;
  EXPECT_FALSE(e.hint(MagCalibration{}, parse_mag_axes("y,x,-z")).has_value());
}

TEST(CliHints, ConstantRollNear180FromColumns) {
  std::string csv = "mx,my,mz,roll_deg,pitch_deg\n";
  for (int i = 0; i < 50; ++i) csv += "20,3,-40," + std::to_string(178 + (i % 3)) + ",1\n";
  TempFile in(csv, "log.csv");
  const auto r = run_cli(heading_args(in.path(), {}));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("maghead: hint: roll is near 180 deg"), std::string::npos) << r.err;
}

// ---- item 9: batch field ----

// The WMM2025 report's test points at 2025.0 and height 0 (tests/data/geomag), as lat_deg,lon_deg only: --date
// and the default height fill the missing columns; printed to 0.1 nT.
TEST(CliFieldBatch, DateAndHeightDefaultsAndUncertaintyColumns) {
  const std::string csv =
      "name,lat_deg,lon_deg\n"
      "a,80,0\n"
      "b,0,120\n"
      "c,-80,240\n";
  TempFile in(csv, "points.csv");
  const auto r = run_cli({"field", "--input", in.path(), "--date", "2025.0"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto rows = rows_of(r.out);
  ASSERT_EQ(rows.size(), 4u);
  const auto& h = rows[0];
  constexpr double kPrinted01Tol_nT = 0.05 + 1e-6;  // half the last printed digit
  const double X[] = {6521.6, 39677.8, 6117.5}, Z[] = {54791.5, -10580.2, -52022.5};
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(std::stod(rows[i + 1][col(h, "X_nT")]), X[i], kPrinted01Tol_nT);
    EXPECT_NEAR(std::stod(rows[i + 1][col(h, "Z_nT")]), Z[i], kPrinted01Tol_nT);
    // The published WMM2025 error model: X 137 nT, I 0.20 deg, D sigma = sqrt(0.26^2 + (5417 / H)^2) deg.
    EXPECT_EQ(std::stod(rows[i + 1][col(h, "uncertainty_X_nT")]), 137.0);
    EXPECT_EQ(std::stod(rows[i + 1][col(h, "uncertainty_I_deg")]), 0.20);
    const double H = std::stod(rows[i + 1][col(h, "H_nT")]);
    EXPECT_NEAR(std::stod(rows[i + 1][col(h, "uncertainty_D_deg")]), std::hypot(0.26, 5417.0 / H), 1e-9);
  }
  EXPECT_EQ(h.back(), "zone");
  EXPECT_EQ(h[col(h, "zone") - 1], "uncertainty_D_deg");
  // The same as --json's uncertainty block.
  const auto j = nlohmann::json::parse(
      run_cli({"field", "--lat", "0", "--lon", "120", "--date", "2025.0", "--json"}).out)["uncertainty"];
  for (const char* k : {"X_nT", "Y_nT", "Z_nT", "H_nT", "F_nT", "I_deg", "D_deg"})
    EXPECT_EQ(std::stod(rows[2][col(h, std::string("uncertainty_") + k)]), j[k].get<double>()) << k;
  // A model without an error model leaves them empty.
  const auto igrf = run_cli({"field", "--input", in.path(), "--date", "2025.0", "--model", "igrf14"});
  ASSERT_EQ(igrf.code, 0) << igrf.err;
  EXPECT_EQ(rows_of(igrf.out)[1][col(h, "uncertainty_X_nT")], "");
}

TEST(CliFieldBatch, BadRowKeepsAlignmentWithDefaults) {
  TempFile in("lat_deg,lon_deg\n80,0\nnorth,0\n0,120\n", "points.csv");
  const auto r = run_cli({"field", "--input", in.path(), "--date", "2025.0", "--height-km", "0"});
  EXPECT_EQ(r.code, 2);
  const auto rows = rows_of(r.out);
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[2][0], "north");
  EXPECT_EQ(rows[2][col(rows[0], "X_nT")], "");
  EXPECT_NEAR(std::stod(rows[3][col(rows[0], "X_nT")]), 39677.8, 0.05 + 1e-6);
  EXPECT_NE(r.err.find(":3: column 'lat_deg'"), std::string::npos) << r.err;
}

TEST(CliFieldBatch, ColumnAndOptionTogetherAreRefusedAndABadDateIsNamed) {
  TempFile in("date,lat_deg,lon_deg\n2025.0,80,0\n", "points.csv");
  const auto both = run_cli({"field", "--input", in.path(), "--date", "2025.0"});
  EXPECT_EQ(both.code, 2);
  EXPECT_NE(both.err.find("has a date column: drop --date"), std::string::npos) << both.err;
  TempFile nodate("lat_deg,lon_deg\n80,0\n", "nodate.csv");
  const auto bad = run_cli({"field", "--input", nodate.path(), "--date", "soon"});
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--date"), std::string::npos) << bad.err;
  EXPECT_TRUE(bad.out.empty());
}

// ---- item 10: the smaller CLI items ----

TEST(CliSmall, FlagsAndInputFlagsGiveUniqueColumnNames) {
  TempFile in("mx,my,mz,roll_deg,pitch_deg,flags,input_flags\n20,3,40,0,0,a,b\n", "log.csv");
  const auto r = run_cli(heading_args(in.path(), {}));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto rows = rows_of(r.out);
  const auto& h = rows[0];
  for (std::size_t i = 0; i < h.size(); ++i)
    for (std::size_t j = i + 1; j < h.size(); ++j) EXPECT_NE(h[i], h[j]) << "column " << h[i] << " twice";
  EXPECT_EQ(rows[1][col(h, "input_input_flags")], "a");
  EXPECT_EQ(rows[1][col(h, "input_flags")], "b");
}

TEST(CliSmall, MistypedCommandSuggestsTheNearest) {
  const auto r = run_cli({"headings", "--input", "x.csv"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown command 'headings' (did you mean 'heading'?)"), std::string::npos) << r.err;
  EXPECT_NE(run_cli({"calibrat"}).err.find("did you mean 'calibrate'?"), std::string::npos);
  const auto far = run_cli({"frobnicate"});
  EXPECT_EQ(far.code, 2);
  EXPECT_NE(far.err.find("commands: "), std::string::npos) << far.err;
  EXPECT_NE(far.err.find("heading"), std::string::npos) << far.err;
}

TEST(CliSmall, PositionalInputWorksLikeInput) {
  TempFile in("mx,my,mz,roll_deg,pitch_deg\n20,3,40,0,0\n", "log.csv");
  const auto pos = run_cli({"heading", in.path(), "--declination-deg", "2"});
  const auto opt = run_cli({"heading", "--input", in.path(), "--declination-deg", "2"});
  ASSERT_EQ(pos.code, 0) << pos.err;
  EXPECT_EQ(pos.out, opt.out);
  EXPECT_FALSE(pos.out.empty());
}

TEST(CliSmall, RangeErrorsNameTheOption) {
  TempFile in("mx,my,mz,roll_deg,pitch_deg\n20,3,40,0,0\n", "log.csv");
  for (const auto& [opt, value] : std::vector<std::pair<std::string, std::string>>{{"--norm-tol", "-1"},
                                                                                   {"--dip-tol-deg", "0"},
                                                                                   {"--tilt-tol", "-0.5"},
                                                                                   {"--weak-h", "0"},
                                                                                   {"--field-norm", "-3"},
                                                                                   {"--gravity", "0"},
                                                                                   {"--dip-deg", "120"}}) {
    const auto r = run_cli(heading_args(in.path(), {opt, value}));
    EXPECT_EQ(r.code, 2) << opt;
    EXPECT_NE(r.err.find(opt + " must be"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("pipeline setting"), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty());
  }
}

TEST(CliSmall, CannotOpenGivesTheOsReasonAndADirectoryIsNamed) {
  const auto missing = run_cli(heading_args("/nonexistent/log.csv", {}));
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("cannot open /nonexistent/log.csv: No such file or directory"), std::string::npos)
      << missing.err;
  TempFile in("x", "log.csv");
  for (const std::vector<std::string>& args :
       {heading_args(in.dir(), {}), std::vector<std::string>{"field", "--input", in.dir(), "--date", "2025.0"},
        heading_args(in.path(), {"--calibration", in.dir()})}) {
    const auto r = run_cli(args);
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(in.dir() + ": is a directory"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("empty file"), std::string::npos) << r.err;
  }
}

TEST(CliSmall, FlaggedRowsDoNotCountStaleOnlyRows) {
  // Four rows, level, field well above weak_h: row 2 repeats row 1 (stale only), row 4 has a magnetometer triple
  // of another norm than the given reference (norm), row 3 is fresh and consistent.
  TempFile in("mx,my,mz,roll_deg,pitch_deg\n20,3,40,0,0\n20,3,40,0,0\n21,3,40,0,0\n80,10,100,0,0\n", "log.csv");
  const double norm = std::sqrt(20.0 * 20 + 3 * 3 + 40 * 40);
  const auto r = run_cli(heading_args(in.path(), {"--json-summary", "--field-norm", fmt17(norm), "--dip-deg",
                                                  fmt17(rad_to_deg(std::atan2(40.0, std::hypot(20.0, 3.0))))}));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["flags"]["stale"], 1);
  EXPECT_EQ(j["flagged_rows"], 1) << j.dump();
}

}  // namespace
}  // namespace maghead
