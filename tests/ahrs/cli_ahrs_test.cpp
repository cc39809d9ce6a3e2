// `maghead ahrs` end to end, in-process, on logs simulated from known truth (ahrs_sim.hpp) and on bad input.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "ahrs_sim.hpp"
#include "maghead/conventions.hpp"
#include "test_support.hpp"

namespace maghead {
namespace {

using test::run_cli;
using test::TempFile;

std::string fmt17(double x) {
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
}

// t_s, gx..gz (rad/s, or deg/s with deg), ax..az (m/s^2), mx..mz (uT), and a pass-through column `note`.
std::string make_csv(const test::SimData& d, bool deg = false) {
  std::string csv = "t_s,gx,gy,gz,ax,ay,az,mx,my,mz,note\n";
  for (std::size_t i = 0; i < d.samples.size(); ++i) {
    const auto& s = d.samples[i];
    const Vec3 g = deg ? Vec3(rad_to_deg(1) * s.gyr_s) : s.gyr_s;
    csv += fmt17(0.01 * double(i));
    for (const Vec3* v : {&g, &s.acc_s, &s.mag_s})
      for (int k = 0; k < 3; ++k) csv += "," + fmt17((*v)[k]);
    csv += ",r" + std::to_string(i) + "\n";
  }
  return csv;
}

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> v;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) v.push_back(l);
  return v;
}

std::vector<std::string> split(const std::string& line) { return test::split_csv_line(line); }

test::SimData turning(double duration_s = 20.0) {
  test::SimConfig c;
  c.duration_s = duration_s;
  c.bias_b = Vec3(0.004, -0.002, 0.003);
  return test::simulate(c, [](double t) { return test::quat_from_euler(0.2 * std::sin(t), 0.1, 0.3 * t); });
}

TEST(CliAhrs, WritesTheContractColumnsAndTracksTheTruth) {
  const auto d = turning();
  TempFile in(make_csv(d), "log.csv");
  const auto r = run_cli({"ahrs", "--input", in.path()});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto L = lines(r.out);
  ASSERT_EQ(L.size(), d.samples.size() + 1);
  EXPECT_EQ(L[0],
            "t_s,note,roll_deg,pitch_deg,magnetic_heading_deg,true_heading_deg,declination_deg,heading_sigma_deg,"
            "inclination_sigma_deg,q_w,q_x,q_y,q_z,gyro_bias_x_rad_s,gyro_bias_y_rad_s,gyro_bias_z_rad_s,flags");
  EXPECT_EQ(r.out.find("nan"), std::string::npos);
  const auto f = split(L.back());
  ASSERT_EQ(f.size(), 17u);
  EXPECT_EQ(f[1], "r" + std::to_string(d.samples.size() - 1));
  // The quaternion rotates body FRD into NED: compare with the truth (printed with 9 decimals).
  const Quat q(std::stod(f[9]), std::stod(f[10]), std::stod(f[11]), std::stod(f[12]));
  EXPECT_GE(q.w(), 0.0);
  const Vec3 e = test::attitude_error_n(q, d.truth.back());
  // After 20 s of turning with 0.2 uT noise on a 22 uT horizontal field: 1 deg (the library tests bound it tighter).
  EXPECT_LT(rad_to_deg(e.norm()), 1.0);
  // The heading column is the quaternion's yaw.
  const Mat3 C = q.toRotationMatrix();
  EXPECT_NEAR(std::stod(f[5]), wrap_heading_deg(rad_to_deg(std::atan2(C(1, 0), C(0, 0)))), 1e-5);
}

TEST(CliAhrs, CausalPrefixOfTheOutputIsTheOutputOfThePrefix) {
  const auto d = turning(6.0);
  const std::string csv = make_csv(d);
  const auto all = lines(csv);
  std::string prefix;
  for (std::size_t i = 0; i < 301; ++i) prefix += all[i] + "\n";
  TempFile a(csv, "a.csv"), b(prefix, "b.csv");
  const auto ra = run_cli({"ahrs", "--input", a.path()}), rb = run_cli({"ahrs", "--input", b.path()});
  ASSERT_EQ(ra.code, 0);
  ASSERT_EQ(rb.code, 0);
  const auto la = lines(ra.out), lb = lines(rb.out);
  ASSERT_EQ(lb.size(), 301u);
  for (std::size_t i = 0; i < lb.size(); ++i) ASSERT_EQ(la[i], lb[i]) << i;
}

TEST(CliAhrs, SmoothWritesEveryRowWithTheSameColumns) {
  const auto d = turning(10.0);
  TempFile in(make_csv(d), "log.csv");
  const auto r = run_cli({"ahrs", "--input", in.path(), "--smooth"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto L = lines(r.out);
  ASSERT_EQ(L.size(), d.samples.size() + 1);
  EXPECT_EQ(split(L[5]).size(), 17u);
  EXPECT_EQ(split(L[5])[1], "r4");
  EXPECT_EQ(r.out.find("nan"), std::string::npos);
}

// --param NAME=VALUE sets a filter parameter by its library name; a bad one is exit 2 naming it, before any row.
TEST(CliAhrs, ParamSetsAFilterParameterByName) {
  const auto d = turning(5.0);
  TempFile in(make_csv(d), "log.csv");
  const auto base = run_cli({"ahrs", "--input", in.path()});
  const auto less =
      run_cli({"ahrs", "--input", in.path(), "--param", "mag_heading_sigma_rad=0.5", "--param", "acc_lowpass_order=1"});
  ASSERT_EQ(base.code, 0) << base.err;
  ASSERT_EQ(less.code, 0) << less.err;
  constexpr std::size_t kHeadingSigma = 7;  // t_s, note, roll, pitch, magnetic, true heading, declination, sigma
  EXPECT_GT(std::stod(split(lines(less.out).back())[kHeadingSigma]),
            std::stod(split(lines(base.out).back())[kHeadingSigma]));  // the magnetometer trusted less
  // The summary names the parameters that differ from their defaults, and only those.
  const auto js = run_cli({"ahrs", "--input", in.path(), "--json-summary", "--param", "gyro_delay_s=0.0023", "--param",
                           "acc_lowpass_order=1"});
  ASSERT_EQ(js.code, 0) << js.err;
  const auto j = nlohmann::json::parse(js.out);
  EXPECT_EQ(j["settings"]["params"], nlohmann::json({{"gyro_delay_s", 0.0023}, {"acc_lowpass_order", 1}}));
  const std::pair<const char*, const char*> bad[] = {{"nosuch=1", "unknown AHRS parameter 'nosuch'"},
                                                     {"mag_delay_s", "NAME=VALUE"},
                                                     {"mag_delay_s=abc", "--param mag_delay_s"},
                                                     {"mag_delay_s=nan", "--param mag_delay_s"},
                                                     {"mag_delay_s=-1", "mag_delay_s"},
                                                     {"gyro_delay_s=0.2", "gyro_delay_s: must be <= 0.1 s"},
                                                     {"acc_lowpass_order=3", "acc_lowpass_order"}};
  for (const auto& [arg, message] : bad) {
    const auto r = run_cli({"ahrs", "--input", in.path(), "--param", arg});
    EXPECT_EQ(r.code, 2) << arg;
    EXPECT_NE(r.err.find(message), std::string::npos) << arg << ": " << r.err;
    EXPECT_EQ(r.out, "") << arg;
  }
}

TEST(CliAhrs, MissingColumnIsAnError) {
  TempFile in("t_s,gx,gy,ax,ay,az\n0,0,0,0,0,9.8\n", "log.csv");
  const auto r = run_cli({"ahrs", "--input", in.path()});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("gz"), std::string::npos) << r.err;
}

TEST(CliAhrs, BadCellsAndTimeGoingBackwardsAreReportedAndSkipped) {
  const auto d = turning(2.0);
  auto L = lines(make_csv(d));
  L[11] = "0.1,nan,0,0,0,0,9.8,20,0,40,x";  // NaN gyro (line 12 of the file)
  L[21] = "0.2,0,0,0,0,,9.8,20,0,40,x";     // empty accelerometer cell (line 22)
  L[31] = "0.05,0,0,0,0,0,9.8,20,0,40,x";   // time going backwards (line 32)
  std::string csv;
  for (const auto& l : L) csv += l + "\n";
  TempFile in(csv, "log.csv");
  const auto r = run_cli({"ahrs", "--input", in.path()});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("log.csv:12:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("log.csv:22:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("log.csv:32:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("does not increase"), std::string::npos) << r.err;
  EXPECT_EQ(lines(r.out).size(), d.samples.size() + 1 - 3);  // everything else kept
  EXPECT_EQ(r.out.find("nan"), std::string::npos);
}

TEST(CliAhrs, EmptyMagnetometerCellsMeanNoSampleAndGapsAreFlagged) {
  const auto d = turning(3.0);
  auto L = lines(make_csv(d));
  for (std::size_t i = 1; i < L.size(); ++i)
    if (i % 4) {  // a magnetometer at a quarter of the rate
      auto f = split(L[i]);
      f[7] = f[8] = f[9] = "";
      std::string l;
      for (std::size_t k = 0; k < f.size(); ++k) l += (k ? "," : "") + f[k];
      L[i] = l;
    }
  L.erase(L.begin() + 150, L.begin() + 200);  // 0.5 s missing: a gap
  std::string csv;
  for (const auto& l : L) csv += l + "\n";
  TempFile in(csv, "log.csv");
  const auto r = run_cli({"ahrs", "--input", in.path()});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("no_mag"), std::string::npos);
  EXPECT_NE(r.out.find("gap"), std::string::npos);
}

TEST(CliAhrs, GyroInDegreesDeclaredRadiansGivesAHint) {
  // A turn at 1 rad/s = 57 deg/s: read as rad/s, 57 rad/s is beyond any MEMS gyro's range (2000 deg/s).
  test::SimConfig c;
  c.duration_s = 3.0;
  const auto d = test::simulate(c, [](double t) { return test::quat_from_euler(0.0, 0.0, 1.0 * t); });
  TempFile in(make_csv(d, true), "log.csv");
  const auto r = run_cli({"ahrs", "--input", in.path()});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--gyro-unit deg/s"), std::string::npos) << r.err;
  const auto ok = run_cli({"ahrs", "--input", in.path(), "--gyro-unit", "deg/s"});
  EXPECT_EQ(ok.code, 0) << ok.err;
}

TEST(CliAhrs, CalibrationThatDoesNotFitIsAnError) {
  const auto d = turning(2.0);
  TempFile in(make_csv(d), "log.csv");
  // A calibration made for data in nT (field_magnitude 48000) applied to uT data.
  TempFile cal(R"({"hard_iron": [0, 0, 0], "soft_iron": [[1,0,0],[0,1,0],[0,0,1]], "field_magnitude": 48000})",
               "cal.json");
  const auto r = run_cli({"ahrs", "--input", in.path(), "--calibration", cal.path()});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("does not fit"), std::string::npos) << r.err;
}

TEST(CliAhrs, RateWithoutTimeColumnAndJsonSummary) {
  const auto d = turning(2.0);
  std::string csv = "gx,gy,gz,ax,ay,az,mx,my,mz\n";
  for (const auto& s : d.samples) {
    std::string l;
    for (const Vec3* v : {&s.gyr_s, &s.acc_s, &s.mag_s})
      for (int k = 0; k < 3; ++k) l += (l.empty() ? "" : ",") + fmt17((*v)[k]);
    csv += l + "\n";
  }
  TempFile in(csv, "log.csv");
  EXPECT_EQ(run_cli({"ahrs", "--input", in.path()}).code, 2);  // neither t_s nor --rate-hz
  const auto r = run_cli({"ahrs", "--input", in.path(), "--rate-hz", "100", "--json-summary"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["rows"], d.samples.size());
  EXPECT_EQ(j["bad_rows"], 0);
  EXPECT_EQ(j["mode"], "real-time");
  EXPECT_EQ(j["settings"]["params"], nlohmann::json::object());  // every parameter at its default
}

TEST(CliAhrs, DeclinationShiftsTrueHeadingOnly) {
  const auto d = turning(3.0);
  TempFile in(make_csv(d), "log.csv");
  const auto r = run_cli({"ahrs", "--input", in.path(), "--declination-deg", "10"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto f = split(lines(r.out).back());
  EXPECT_NEAR(wrap_difference_deg(std::stod(f[5]) - std::stod(f[4])), 10.0, 1e-5);
  EXPECT_EQ(f[6], "10.000000");
}

// The same log with a header renamed: `names` replaces "t_s,gx,gy,gz,ax,ay,az,mx,my,mz".
std::string renamed(const std::string& csv, const std::string& names) {
  return names + csv.substr(csv.find(",note\n"));
}

// A log whose columns are named as loggers name them (x-io's GUI export, the BROAD files' CSV form) reads as the
// same log under the roles' own names: the rows after the header are equal byte for byte, the gyro's unit is taken
// from the names, and stderr says what was recognised. --columns and --gyro-unit still decide where given.
TEST(CliAhrs, ColumnsNamedAsLoggersNameThemAreRecognised) {
  const auto d = turning(3.0);
  const std::string deg = make_csv(d, true), rad = make_csv(d);
  TempFile canon_deg(deg, "canon_deg.csv"), canon_rad(rad, "canon_rad.csv");
  const auto ref_deg = run_cli({"ahrs", "--input", canon_deg.path(), "--gyro-unit", "deg/s"});
  const auto ref_rad = run_cli({"ahrs", "--input", canon_rad.path()});
  ASSERT_EQ(ref_deg.code, 0) << ref_deg.err;
  ASSERT_EQ(ref_rad.code, 0) << ref_rad.err;
  const auto body = [](const std::string& out) { return out.substr(out.find('\n')); };

  TempFile xio(renamed(deg,
                       "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X (g),"
                       "Accelerometer Y (g),Accelerometer Z (g),Magnetometer X (uT),Magnetometer Y (uT),"
                       "Magnetometer Z (uT)"),
               "xio.csv");
  const auto a = run_cli({"ahrs", "--input", xio.path()});
  ASSERT_EQ(a.code, 0) << a.err;
  EXPECT_EQ(body(a.out), body(ref_deg.out));
  EXPECT_EQ(a.out.rfind("Time (s),note,roll_deg,", 0), 0u) << a.out.substr(0, 80);
  EXPECT_NE(a.err.find("gx='Gyroscope X (deg/s)', gy='Gyroscope Y (deg/s)'"), std::string::npos) << a.err;
  EXPECT_NE(a.err.find("t_s='Time (s)'"), std::string::npos) << a.err;
  EXPECT_NE(a.err.find("gyro in deg/s, as its columns' names say"), std::string::npos) << a.err;

  TempFile broad(
      renamed(rad,
              "t_s,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,mag_x_uT,mag_y_uT,mag_z_uT"),
      "broad.csv");
  const auto b = run_cli({"ahrs", "--input", broad.path()});
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_EQ(b.out, ref_rad.out);  // the time column keeps its name t_s: the whole output is the same
  EXPECT_EQ(b.err.find("gyro in"), std::string::npos) << b.err;  // rad/s is the default: nothing to say

  // An explicit --gyro-unit is used, and a contradiction with the names is said.
  const auto c = run_cli({"ahrs", "--input", broad.path(), "--gyro-unit", "deg/s"});
  EXPECT_NE(c.err.find("--gyro-unit deg/s, but the gyro columns' names say rad/s"), std::string::npos) << c.err;
  // --columns wins over a recognised name: gz mapped to the x column.
  const auto m = run_cli({"ahrs", "--input", xio.path(), "--columns", "gz=Gyroscope X (deg/s),gx=Gyroscope Z (deg/s)"});
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_NE(body(m.out), body(ref_deg.out));
  EXPECT_NE(m.err.find("gy='Gyroscope Y (deg/s)'"), std::string::npos) << m.err;
  EXPECT_EQ(m.err.find("gx='"), std::string::npos) << m.err;

  // Two columns that both name gx: none is taken, and the missing column is an error as before.
  TempFile two(renamed(rad,
                       "t_s,gyr_x_rad_s,gyr_y_rad_s,gyr_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,gyro_x,mag_y_uT,"
                       "mag_z_uT"),
               "two.csv");
  const auto t = run_cli({"ahrs", "--input", two.path()});
  EXPECT_EQ(t.code, 2);
  EXPECT_NE(t.err.find("missing required column 'gx'"), std::string::npos) << t.err;
  EXPECT_TRUE(t.out.empty());
}

TEST(CliAhrs, FusionLogWithHeldMagnetometerRunsThrough) {
  const std::string path = std::string(MAGHEAD_SHARED_DIR) + "/data/fusion_sensor_data.csv";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " absent";
  const auto r = run_cli(
      {"ahrs", "--input", path, "--gyro-unit", "deg/s", "--sensor-axes", "x,-y,-z", "--columns",
       "t_s=Time (s),gx=Gyroscope X (deg/s),gy=Gyroscope Y (deg/s),gz=Gyroscope Z (deg/s),ax=Accelerometer X (g),"
       "ay=Accelerometer Y (g),az=Accelerometer Z (g),mx=Magnetometer X (uT),my=Magnetometer Y (uT),"
       "mz=Magnetometer Z (uT)"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto L = lines(r.out);
  EXPECT_EQ(L.size(), 13514u + 1);
  EXPECT_NE(r.out.find("mag_held"), std::string::npos);
  EXPECT_EQ(r.out.find("nan"), std::string::npos);
  // x-io's names are recognised, the gyro's unit with them: the same output without --columns and --gyro-unit.
  const auto plain = run_cli({"ahrs", "--input", path, "--sensor-axes", "x,-y,-z"});
  ASSERT_EQ(plain.code, 0) << plain.err;
  EXPECT_EQ(plain.out, r.out);
}

}  // namespace
}  // namespace maghead
