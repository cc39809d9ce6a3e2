// `maghead heading` end to end, in-process, on synthetic logs written from known truth.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "maghead/conventions.hpp"
#include "maghead/geomag.hpp"
#include "maghead/heading.hpp"
#include "synthetic_log.hpp"
#include "test_support.hpp"

namespace maghead {
namespace {

using test::run_cli;
using test::SyntheticTruth;
using test::TempFile;

// Output is printed with 6 decimals (5e-7 deg rounding) and the input CSV with 17 significant digits, so a
// noise-free log reproduces the truth to rounding; 1e-5 deg leaves margin for the cos/sin of the written inputs.
constexpr double kPrintedTol_deg = 1e-5;

std::string fmt17(double x) {
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
}

// A CSV with columns t_s, mx, my, mz and ax, ay, az or roll_deg, pitch_deg, plus a pass-through column `truth`.
std::string make_csv(const std::vector<test::SyntheticSample>& samples, bool accelerometer) {
  std::string csv = accelerometer ? "t_s,mx,my,mz,ax,ay,az,truth\n" : "pitch_deg,t_s,mz,my,mx,roll_deg,truth\n";
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const auto& s = samples[i];
    const std::string t = fmt17(0.01 * static_cast<double>(i)), truth = fmt17(rad_to_deg(s.attitude.yaw_rad));
    if (accelerometer) {
      csv += t + "," + fmt17(s.m_s.x()) + "," + fmt17(s.m_s.y()) + "," + fmt17(s.m_s.z()) + "," + fmt17(s.f_s.x()) +
             "," + fmt17(s.f_s.y()) + "," + fmt17(s.f_s.z()) + "," + truth + "\n";
    } else {
      csv += fmt17(rad_to_deg(s.pitch_meas_rad)) + "," + t + "," + fmt17(s.m_s.z()) + "," + fmt17(s.m_s.y()) + "," +
             fmt17(s.m_s.x()) + "," + fmt17(rad_to_deg(s.roll_meas_rad)) + "," + truth + "\n";
    }
  }
  return csv;
}

struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::size_t col(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return i;
    ADD_FAILURE() << "no column " << name;
    return 0;
  }
};

std::vector<std::string> split(const std::string& line) { return test::split_csv_line(line); }

Table parse(const std::string& text) {
  Table t;
  std::stringstream ss(text);
  std::string line;
  std::getline(ss, line);
  t.header = split(line);
  while (std::getline(ss, line)) t.rows.push_back(split(line));
  return t;
}

const std::string kCalibrationJson = R"({"hard_iron": [12.0, -7.5, 4.0],
  "soft_iron": [[1.04, 0.02, -0.01], [0.02, 0.97, 0.015], [-0.01, 0.015, 1.01]]})";

// A magnetometer chip with axes of its own (the MPU-9250's: sensor x, y, z = its y, x, -z): --mag-axes gives the
// rows of the log in sensor axes byte for byte (the mapping moves and negates numbers: exact), and the summary says
// the mapping.
TEST(CliHeading, MagAxesMapsAMagnetometerChipIntoSensorAxes) {
  SyntheticTruth t;
  TempFile in(make_csv(test::make_samples(t, 200, 5), true), "log.csv");
  TempFile chip(test::with_mag_axes_columns(test::read_file(in.path()), "y,x,-z"), "chip.csv");
  const auto base = run_cli({"heading", "--input", in.path(), "--declination-deg", "2"});
  const auto mapped = run_cli({"heading", "--input", chip.path(), "--declination-deg", "2", "--mag-axes", "y,x,-z"});
  ASSERT_EQ(base.code, 0) << base.err;
  ASSERT_EQ(mapped.code, 0) << mapped.err;
  EXPECT_EQ(mapped.out, base.out);
  const auto unmapped = run_cli({"heading", "--input", chip.path(), "--declination-deg", "2"});
  EXPECT_NE(unmapped.out, base.out);
  const auto j =
      nlohmann::json::parse(run_cli({"heading", "--input", chip.path(), "--mag-axes", "y,x,-z", "--json-summary"}).out);
  EXPECT_EQ(j["settings"]["mag_axes"], "y,x,-z");
  const auto bad = run_cli({"heading", "--input", chip.path(), "--mag-axes", "y,y,z"});
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("magnetometer axes 'y,y,z': magnetometer axis y is used twice"), std::string::npos) << bad.err;
}

TEST(CliHeading, RecoversTruthForMappingsAndBothAttitudeSources) {
  for (const char* axes : {"x,y,z", "x,-y,-z", "y,x,-z"}) {
    for (bool acc : {true, false}) {
      SyntheticTruth t;
      t.calibration = test::example_calibration();
      t.axes = parse_sensor_axes(axes);
      TempFile in(make_csv(test::make_samples(t, 100, 21), acc), "log.csv");
      TempFile cal(kCalibrationJson, "cal.json");
      const auto r = run_cli({"heading", "--input", in.path(), "--calibration", cal.path(), "--sensor-axes", axes,
                              "--declination-deg", fmt17(rad_to_deg(t.declination_rad))});
      ASSERT_EQ(r.code, 0) << r.err;
      const Table tab = parse(r.out);
      ASSERT_EQ(tab.rows.size(), 100u);
      EXPECT_EQ(tab.header[0], "t_s");
      EXPECT_EQ(tab.header.back(), "truth");  // passed through
      const std::size_t th = tab.col("true_heading_deg"), tr = tab.col("truth"), mh = tab.col("magnetic_heading_deg");
      for (const auto& row : tab.rows) {
        EXPECT_NEAR(wrap_difference_deg(std::stod(row[th]) - std::stod(row[tr])), 0.0, kPrintedTol_deg) << axes;
        EXPECT_NEAR(wrap_difference_deg(std::stod(row[th]) - std::stod(row[mh])), rad_to_deg(t.declination_rad),
                    kPrintedTol_deg);
      }
    }
  }
}

TEST(CliHeading, BadRowsReportedFlaggedAndContinued) {
  SyntheticTruth t;
  auto samples = test::make_samples(t, 5, 22);
  std::string csv = make_csv(samples, true);
  // Line 3 (second data row): a non-numeric field; line 5: a missing field.
  std::vector<std::string> lines;
  std::stringstream ss(csv);
  for (std::string l; std::getline(ss, l);) lines.push_back(l);
  lines[2] = "0.01,abc,1,2,0,0,-9.8,0";
  lines[4] = "0.03,1,2,3,0,0,-9.8";
  lines[5] = "0.04,1e200,2,3,0,0,-9.8,0";  // finite input whose norm overflows: never printed as inf
  std::string bad;
  for (const auto& l : lines) bad += l + "\n";
  TempFile in(bad, "log.csv");
  const auto r = run_cli({"heading", "--input", in.path()});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("log.csv:3: column 'mx': not a number ('abc')"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("log.csv:5: expected 8 fields, got 7"), std::string::npos) << r.err;
  const Table tab = parse(r.out);
  ASSERT_EQ(tab.rows.size(), 5u);
  const std::size_t fl = tab.col("flags"), th = tab.col("true_heading_deg");
  EXPECT_EQ(tab.rows[1][fl], "bad_row");
  EXPECT_EQ(tab.rows[1][th], "");
  EXPECT_EQ(tab.rows[3][fl], "bad_row");
  EXPECT_NE(tab.rows[2][th], "");  // the good rows are kept
  EXPECT_EQ(tab.rows[4][fl], "bad_row");
  EXPECT_NE(r.err.find("log.csv:6: values too large"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("inf"), std::string::npos);
  EXPECT_EQ(r.out.find("nan"), std::string::npos);
}

TEST(CliHeading, MissingColumnIsAnErrorBeforeAnyOutput) {
  TempFile in("t_s,mx,my,ax,ay,az\n0,1,2,0,0,-1\n", "log.csv");
  const auto r = run_cli({"heading", "--input", in.path()});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find("missing required column 'mz'"), std::string::npos) << r.err;
  TempFile no_att("mx,my,mz\n1,2,3\n", "log.csv");
  const auto r2 = run_cli({"heading", "--input", no_att.path()});
  EXPECT_EQ(r2.code, 2);
  EXPECT_EQ(r2.out, "");
  EXPECT_NE(r2.err.find("ax,ay,az"), std::string::npos) << r2.err;
}

TEST(CliHeading, ImproperAxisMappingRejected) {
  TempFile in("mx,my,mz,ax,ay,az\n1,2,3,0,0,-1\n", "log.csv");
  const auto r = run_cli({"heading", "--input", in.path(), "--sensor-axes", "x,y,-z"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find("reflection"), std::string::npos) << r.err;
}

TEST(CliHeading, ColumnMappingAndSummary) {
  // Level body, field north and down: magnetic heading 0; a held magnetometer value on the third row.
  TempFile in(
      "Time (s),Mag X,Mag Y,Mag Z,Acc X,Acc Y,Acc Z\n"
      "0,20,0,-40,0,0,1\n0.1,20,0,-40.5,0,0,1\n0.2,20,0,-40.5,0,0,1\n",
      "log.csv");
  const auto r = run_cli({"heading", "--input", in.path(), "--columns",
                          "t_s=Time (s),mx=Mag X,my=Mag Y,mz=Mag Z,ax=Acc X,ay=Acc Y,az=Acc Z", "--sensor-axes",
                          "x,-y,-z", "--declination-deg", "3", "--json-summary"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);  // only the summary: no --output
  EXPECT_EQ(j["rows"], 3);
  EXPECT_EQ(j["bad_rows"], 0);
  EXPECT_EQ(j["flags"]["stale"], 1);
  EXPECT_EQ(j["settings"]["sensor_axes"], "x,-y,-z");
  EXPECT_EQ(j["settings"]["references"]["gravity"], 1.0);  // data in g
  EXPECT_NEAR(j["heading"]["circular_mean_true_heading_deg"].get<double>(), 3.0, 1e-9);
  // Equal headings: a spread of zero to rounding (1e-6 deg covers R = 1 - 1e-16), never printed as -0.0.
  const double spread = j["heading"]["circular_std_deg"].get<double>();
  EXPECT_LT(spread, 1e-6);
  EXPECT_FALSE(std::signbit(spread));
}

TEST(CliHeading, OutputFileAndOptionConflicts) {
  TempFile in("mx,my,mz,ax,ay,az\n20,0,40,0,0,-9.8\n", "log.csv");
  const std::string out = in.dir() + "/out.csv";
  const auto r = run_cli({"heading", "--input", in.path(), "--output", out, "--declination-deg", "-2.5"});
  ASSERT_EQ(r.code, 0) << r.err;
  const Table tab = parse(test::read_file(out));
  ASSERT_EQ(tab.rows.size(), 1u);
  EXPECT_EQ(tab.rows[0][tab.col("true_heading_deg")], "357.500000");
  EXPECT_NEAR(std::stod(tab.rows[0][tab.col("dip_deg")]), rad_to_deg(std::atan2(40.0, 20.0)), kPrintedTol_deg);
  const auto c = run_cli({"heading", "--input", in.path(), "--declination-deg", "1", "--lat", "10"});
  EXPECT_EQ(c.code, 2);
  EXPECT_EQ(c.out, "");
}

// Per-row positions: the model is evaluated once per distinct (lat, lon, height, date), its declination is applied
// and its inclination is the dip reference. Expected values come from geomag::evaluate (tested by the geomag area
// against the official WMM test values).
TEST(CliHeading, PerRowModelDeclinationIsCachedAndApplied) {
  TempFile in(
      "mx,my,mz,ax,ay,az,lat_deg,lon_deg,height_km,date\n"
      "20,0,40,0,0,-9.8,52.5,13.3,0,2025.5\n20,0.5,40,0,0,-9.8,52.5,13.3,0,2025.5\n"
      "20,0,40,0,0,-9.8,-33.9,151.2,0,2025-07-01\n20,0,40,0,0,-9.8,95,151.2,0,2025.5\n",
      "log.csv");
  const std::string out = in.dir() + "/out.csv";
  const auto r = run_cli({"heading", "--input", in.path(), "--output", out, "--json-summary"});
  EXPECT_EQ(r.code, 2);  // the latitude 95 row
  EXPECT_NE(r.err.find("log.csv:5:"), std::string::npos) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["settings"]["model_evaluations"], 2);
  const auto model = geomag::resolve_model(std::string(geomag::kDefaultModel));
  const double d_berlin = geomag::evaluate(*model, 52.5, 13.3, 0, 2025.5).D_deg;
  const double d_sydney = geomag::evaluate(*model, -33.9, 151.2, 0, geomag::parse_date("2025-07-01", "")).D_deg;
  const Table tab = parse(test::read_file(out));
  ASSERT_EQ(tab.rows.size(), 4u);
  const std::size_t dc = tab.col("declination_deg"), th = tab.col("true_heading_deg");
  EXPECT_NEAR(std::stod(tab.rows[0][dc]), d_berlin, kPrintedTol_deg);
  EXPECT_NEAR(std::stod(tab.rows[0][th]), wrap_heading_deg(d_berlin), kPrintedTol_deg);  // field due north
  EXPECT_NEAR(std::stod(tab.rows[2][dc]), d_sydney, kPrintedTol_deg);
  EXPECT_EQ(tab.rows[3][tab.col("flags")], "bad_row");
}

// The reading thread changes nothing: --threads 1 and 2 write the same bytes and messages, across batch borders,
// with bad rows (also the first and last rows of a batch), per-row model positions, quoted passed-through fields.
TEST(CliHeading, ThreadedReadingGivesTheSameOutput) {
  std::string csv = "t_s,mx,my,mz,ax,ay,az,lat_deg,lon_deg,date,note\n";
  for (int i = 0; i < 3000; ++i) {
    const std::string t = std::to_string(0.01 * i);
    if (i == 5 || i == 1023 || i == 1024 || i == 2047 || i == 2999) {
      csv += t + ",20,x,40,0,0,-9.8,52.5,13.3,2025.5,bad\n";
      continue;
    }
    if (i == 1500) {
      csv += t + ",20,0\n";  // too few fields
      continue;
    }
    const double lat = i < 1200 ? 52.5 : (i < 2100 ? 48.1 : -33.9);
    csv += t + "," + std::to_string(20 + 0.01 * (i % 13)) + "," + std::to_string(0.3 * ((i * 7) % 11) - 1.5) +
           ",40,0.1,-0.2,-9.8," + std::to_string(lat) + ",13.3,2025.5,\"a,\"\"b\"\"\"\n";
  }
  TempFile in(csv, "log.csv");
  const std::string out1 = in.dir() + "/out1.csv", out2 = in.dir() + "/out2.csv";
  const auto r1 = run_cli({"heading", "--input", in.path(), "--output", out1, "--threads", "1", "--json-summary"});
  const auto r2 = run_cli({"heading", "--input", in.path(), "--output", out2, "--threads", "2", "--json-summary"});
  EXPECT_EQ(r1.code, 2);
  EXPECT_EQ(r2.code, 2);
  EXPECT_EQ(r1.err, r2.err);
  EXPECT_EQ(r1.out, r2.out);
  const std::string text1 = test::read_file(out1);
  EXPECT_EQ(text1, test::read_file(out2));
  const auto j = nlohmann::json::parse(r1.out);
  EXPECT_EQ(j["rows"], 3000);
  EXPECT_EQ(j["bad_rows"], 6);
  EXPECT_EQ(j["settings"]["model_evaluations"], 3);
  const Table tab = parse(text1);
  ASSERT_EQ(tab.rows.size(), 3000u);
  EXPECT_EQ(tab.rows[1023][tab.col("flags")], "bad_row");
  EXPECT_EQ(tab.rows[1023][tab.col("t_s")], std::to_string(0.01 * 1023));
}

// The norm reference from the calibration's field_magnitude: a disturbance present from the first row is flagged
// (a running estimate would take it as the reference), and --field-norm overrides it.
TEST(CliHeading, CalibrationFieldMagnitudeIsTheNormReference) {
  // |(20, 0, 40)| = 44.72; the first 300 rows read 20 % high, the last 100 are clean.
  std::string csv = "mx,my,mz,ax,ay,az\n";
  for (int i = 0; i < 400; ++i) {
    const double k = i < 300 ? 1.2 : 1.0;
    csv +=
        std::to_string(20 * k) + "," + std::to_string(0.001 * (i % 7)) + "," + std::to_string(40 * k) + ",0,0,-9.8\n";
  }
  TempFile in(csv, "log.csv");
  TempFile cal(R"({"hard_iron": [0, 0, 0], "soft_iron": [[1,0,0],[0,1,0],[0,0,1]], "field_magnitude": 44.72136})",
               "cal.json");
  const auto with_cal = run_cli({"heading", "--input", in.path(), "--calibration", cal.path(), "--json-summary"});
  ASSERT_EQ(with_cal.code, 0) << with_cal.err;
  const auto j = nlohmann::json::parse(with_cal.out);
  EXPECT_EQ(j["flags"]["norm"], 300);
  EXPECT_EQ(j["settings"]["references"]["field_norm_source"], "calibration field_magnitude");
  EXPECT_DOUBLE_EQ(j["settings"]["references"]["field_norm"].get<double>(), 44.72136);

  TempFile plain(R"({"hard_iron": [0, 0, 0], "soft_iron": [[1,0,0],[0,1,0],[0,0,1]]})", "plain.json");
  const auto running = run_cli({"heading", "--input", in.path(), "--calibration", plain.path(), "--json-summary"});
  ASSERT_EQ(running.code, 0) << running.err;
  const auto jr = nlohmann::json::parse(running.out);
  EXPECT_EQ(jr["settings"]["references"]["field_norm_source"], "running estimate");
  EXPECT_EQ(jr["flags"]["norm"], 100);  // the disturbance became the reference; the clean rows are flagged

  const auto given = run_cli(
      {"heading", "--input", in.path(), "--calibration", cal.path(), "--field-norm", "53.665", "--json-summary"});
  ASSERT_EQ(given.code, 0) << given.err;
  const auto jg = nlohmann::json::parse(given.out);
  EXPECT_EQ(jg["settings"]["references"]["field_norm_source"], "--field-norm");
  EXPECT_EQ(jg["flags"]["norm"], 100);

  TempFile bad(R"({"hard_iron": [0, 0, 0], "soft_iron": [[1,0,0],[0,1,0],[0,0,1]], "field_magnitude": -1})",
               "bad.json");
  const auto b = run_cli({"heading", "--input", in.path(), "--calibration", bad.path()});
  EXPECT_EQ(b.code, 2);
  EXPECT_NE(b.err.find("field_magnitude"), std::string::npos) << b.err;
}

// With per-row positions the calibration's F is scaled by the model's F relative to the first position: the
// reference follows the Earth's field along a route. Expected references from geomag::evaluate.
TEST(CliHeading, CalibrationFieldMagnitudeScaledByTheModelAlongARoute) {
  const auto model = geomag::resolve_model(std::string(geomag::kDefaultModel));
  const double F_berlin = geomag::evaluate(*model, 52.5, 13.3, 0, 2025.5).F_nT;
  const double F_sydney = geomag::evaluate(*model, -33.9, 151.2, 0, 2025.5).F_nT;
  const double scale = F_sydney / F_berlin;
  ASSERT_GT(std::abs(scale - 1.0), 0.1);  // the two references differ by more than the 6 % tolerance
  // Berlin rows at |m| = 50; Sydney rows at 50 * scale (consistent) and at 50 (inconsistent there).
  const std::string m50 = "30,0,40", ms = std::to_string(30 * scale) + ",0," + std::to_string(40 * scale);
  TempFile in("mx,my,mz,ax,ay,az,lat_deg,lon_deg,date\n" + m50 + ",0,0,-9.8,52.5,13.3,2025.5\n" + ms +
                  ",0,0,-9.8,-33.9,151.2,2025.5\n" + m50 + ",0,0,-9.8,-33.9,151.2,2025.5\n",
              "log.csv");
  TempFile cal(R"({"hard_iron": [0, 0, 0], "soft_iron": [[1,0,0],[0,1,0],[0,0,1]], "field_magnitude": 50})",
               "cal.json");
  const std::string out = in.dir() + "/out.csv";
  const auto r = run_cli({"heading", "--input", in.path(), "--output", out, "--calibration", cal.path(), "--dip-deg",
                          "53.130102", "--json-summary"});  // the data's dip, not the model's
  ASSERT_EQ(r.code, 0) << r.err;
  const Table tab = parse(test::read_file(out));
  ASSERT_EQ(tab.rows.size(), 3u);
  const std::size_t fc = tab.col("flags");
  EXPECT_EQ(tab.rows[0][fc], "");
  EXPECT_EQ(tab.rows[1][fc], "");
  EXPECT_EQ(tab.rows[2][fc], "norm");
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["settings"]["references"]["field_norm"].get<double>(), 50 * scale, 1e-9);
}

}  // namespace
}  // namespace maghead
