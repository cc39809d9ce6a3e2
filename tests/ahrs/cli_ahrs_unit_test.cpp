// `maghead ahrs`: the gyro-unit consistency check (src/cli/sensor_check.hpp) on simulated slow motion with
// known units, on the 11 shared BROAD trials (rad/s) and the x-io Fusion log (deg/s), each in its right unit
// (no alarm) and in the wrong one (caught); the magnetometer-axes check of the same stretches (a magnetometer chip
// with axes of its own, --mag-axes); and the live pipe (each row answered while the input is open).
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "ahrs_sim.hpp"
#include "maghead/axes.hpp"
#include "maghead/conventions.hpp"
#include "test_support.hpp"

namespace maghead {
namespace {

using test::run_cli;
using test::TempFile;

using test::num;

// t_s, gx..gz times `gyro_factor` (rad/s data: 1; deg/s data: 180/pi), ax..az, and mx..mz unless !mag.
std::string make_csv(const test::SimData& d, double gyro_factor, bool mag = true) {
  std::string csv = mag ? "t_s,gx,gy,gz,ax,ay,az,mx,my,mz\n" : "t_s,gx,gy,gz,ax,ay,az\n";
  for (std::size_t i = 0; i < d.samples.size(); ++i) {
    const auto& s = d.samples[i];
    const Vec3 g = gyro_factor * s.gyr_s;
    csv += num(0.01 * double(i));
    for (const Vec3* v : {&g, &s.acc_s, &s.mag_s}) {
      if (v == &s.mag_s && !mag) break;
      for (int k = 0; k < 3; ++k) csv += "," + num((*v)[k]);
    }
    csv += "\n";
  }
  return csv;
}

// The same log with the magnetometer's columns as a chip with axes `mag_axes` reports them: the readings in sensor
// axes are m_s = C_s_m m_chip, so the chip's columns hold C_s_m^T m_s (a signed permutation: exact).
std::string with_mag_axes(const test::SimData& d, const std::string& mag_axes) {
  test::SimData c = d;
  const Mat3 C_m_s = parse_mag_axes(mag_axes).C_s_m.transpose();
  for (auto& s : c.samples) s.mag_s = C_m_s * s.mag_s;
  return make_csv(c, 1.0);
}

// Slow motion: a tilt swaying by 0.3 rad at 0.5 rad/s (peak rate 0.15 rad/s = 8.6 deg/s) while turning at
// 0.1 rad/s: in deg/s the numbers read as rad/s stay far below the 2000 deg/s full-scale test (8.6 < 34.9).
test::SimData slow_motion() {
  test::SimConfig c;
  c.duration_s = 30.0;
  c.bias_b = Vec3(0.003, -0.002, 0.001);
  return test::simulate(c, [](double t) { return test::quat_from_euler(0.3 * std::sin(0.5 * t), 0.1, 0.1 * t); });
}

TEST(CliAhrsUnit, SlowMotionInDegreesDeclaredRadiansIsCaughtBeforeAnyRow) {
  const auto d = slow_motion();
  TempFile deg(make_csv(d, 1.0 / kRadPerDeg), "deg.csv"), rad(make_csv(d, 1.0), "rad.csv");
  const auto wrong = run_cli({"ahrs", "--input", deg.path()});
  EXPECT_EQ(wrong.code, 2);
  EXPECT_NE(wrong.err.find("deg.csv:"), std::string::npos) << wrong.err;
  EXPECT_NE(wrong.err.find("use --gyro-unit deg/s"), std::string::npos) << wrong.err;
  EXPECT_TRUE(wrong.out.empty()) << "a gyro in the wrong unit writes no row: " << wrong.out.substr(0, 300);
  // --no-sensor-checks: the unit as declared, used as it is.
  const auto unchecked = run_cli({"ahrs", "--input", deg.path(), "--no-sensor-checks"});
  EXPECT_EQ(unchecked.code, 0) << unchecked.err;
  EXPECT_EQ(std::count(unchecked.out.begin(), unchecked.out.end(), '\n'), std::ptrdiff_t(d.samples.size() + 1));
  const auto reverse = run_cli({"ahrs", "--input", rad.path(), "--gyro-unit", "deg/s"});
  EXPECT_EQ(reverse.code, 2);
  EXPECT_NE(reverse.err.find("use --gyro-unit rad/s"), std::string::npos) << reverse.err;
  for (const auto& ok :
       {run_cli({"ahrs", "--input", deg.path(), "--gyro-unit", "deg/s"}), run_cli({"ahrs", "--input", rad.path()})}) {
    EXPECT_EQ(ok.code, 0) << ok.err;
    EXPECT_EQ(std::count(ok.out.begin(), ok.out.end(), '\n'), std::ptrdiff_t(d.samples.size() + 1));
  }
}

TEST(CliAhrsUnit, RotationAboutTheVerticalWithoutMagnetometerSaysNothing) {
  // Turning about the vertical only, no magnetometer: gravity does not move in either unit -- undecidable, so
  // the wrong unit (deg/s numbers read as rad/s: 0.3 rad/s becomes 17 rad/s, below the full-scale test) passes.
  test::SimConfig c;
  c.duration_s = 20.0;
  const auto d = test::simulate(c, [](double t) { return test::quat_from_euler(0.0, 0.0, 0.3 * t); });
  TempFile in(make_csv(d, 1.0 / kRadPerDeg, false), "yaw.csv");
  const auto r = run_cli({"ahrs", "--input", in.path()});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("--gyro-unit"), std::string::npos) << r.err;
}

// A magnetometer chip whose axes are not the gyro's: the MPU-9250's AK8963 (sensor x, y, z = its y, x, -z), the
// ICM-20948's AK09916 (x, -y, -z) and a chip that reports its x reversed (-x, y, z: a reflection, told from its
// mirror x, -y, -z only by the dip, which the simulation puts at +63 deg). The check finds each mapping from how
// the field turns against the gyro, before any row is written; with it given, the rows are those of the log in
// sensor axes byte for byte (the mapping moves and negates numbers: exact).
TEST(CliAhrsUnit, MagnetometerWithAxesOfItsOwnIsCaughtAndMappedByMagAxes) {
  // A hand turning a board about all its axes (roll and pitch sways of 0.4 and 0.3 rad at unrelated periods, a
  // turn at 0.2 rad/s): a turn about one axis alone leaves mappings that differ by a half-turn about it alike.
  test::SimConfig c;
  c.duration_s = 40.0;
  c.bias_b = Vec3(0.003, -0.002, 0.001);
  const auto d = test::simulate(
      c, [](double t) { return test::quat_from_euler(0.4 * std::sin(0.7 * t), 0.3 * std::sin(0.45 * t), 0.2 * t); });
  TempFile canonical(make_csv(d, 1.0), "sensor_axes.csv");
  const auto base = run_cli({"ahrs", "--input", canonical.path()});
  ASSERT_EQ(base.code, 0) << base.err;
  EXPECT_EQ(base.err.find("--mag-axes"), std::string::npos) << base.err;
  for (const std::string spec : {"y,x,-z", "x,-y,-z", "-x,y,z"}) {
    TempFile chip(with_mag_axes(d, spec), "chip.csv");
    const auto wrong = run_cli({"ahrs", "--input", chip.path()});
    EXPECT_EQ(wrong.code, 2) << spec;
    EXPECT_NE(wrong.err.find("chip.csv:"), std::string::npos) << wrong.err;
    EXPECT_NE(wrong.err.find("the magnetometer does not turn with the gyro"), std::string::npos) << wrong.err;
    EXPECT_NE(wrong.err.find("use --mag-axes " + spec + ";"), std::string::npos) << spec << ": " << wrong.err;
    EXPECT_TRUE(wrong.out.empty()) << spec << ": rows written: " << wrong.out.substr(0, 200);
    const auto mapped = run_cli({"ahrs", "--input", chip.path(), "--mag-axes", spec});
    EXPECT_EQ(mapped.code, 0) << spec << ": " << mapped.err;
    EXPECT_EQ(mapped.out, base.out) << spec;
  }
  // --no-sensor-checks: the axes as given, used as they are (the escape from a check that would be wrong).
  TempFile chip(with_mag_axes(d, "y,x,-z"), "chip.csv");
  const auto unchecked = run_cli({"ahrs", "--input", chip.path(), "--no-sensor-checks"});
  EXPECT_EQ(unchecked.code, 0) << unchecked.err;
  EXPECT_EQ(std::count(unchecked.out.begin(), unchecked.out.end(), '\n'), std::ptrdiff_t(d.samples.size() + 1));
  EXPECT_NE(unchecked.out, base.out);
  // A --mag-axes the data do not need is caught the same way, the suggestion composed with it.
  const auto needless = run_cli({"ahrs", "--input", canonical.path(), "--mag-axes", "y,x,-z"});
  EXPECT_EQ(needless.code, 2);
  EXPECT_NE(needless.err.find("use --mag-axes x,y,z;"), std::string::npos) << needless.err;
  // The summary says which mapping was used.
  const auto summary = run_cli({"ahrs", "--input", chip.path(), "--mag-axes", "y , x, -Z", "--json-summary"});
  EXPECT_EQ(summary.code, 0) << summary.err;
  EXPECT_NE(summary.out.find("\"mag_axes\": \"y,x,-z\""), std::string::npos) << summary.out;
}

TEST(CliAhrsUnit, BadMagAxesAreRejectedNamingTheSpec) {
  TempFile in("t_s,gx,gy,gz,ax,ay,az,mx,my,mz\n0,0,0,0,0,0,-9.81,20,0,40\n", "one.csv");
  for (const auto& [spec, part] : std::vector<std::pair<std::string, std::string>>{
           {"x,x,z", "magnetometer axes 'x,x,z': magnetometer axis x is used twice"},
           {"x,y", "magnetometer axes 'x,y': expected 3 comma-separated items (the sensor's x, y, z)"},
           {"x,y,w", "each item must be x, y or z"}}) {
    const auto r = run_cli({"ahrs", "--input", in.path(), "--mag-axes", spec});
    EXPECT_EQ(r.code, 2) << spec;
    EXPECT_NE(r.err.find(part), std::string::npos) << spec << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << spec;
  }
}

// ---- the plausibility hints (maghead/plausibility.hpp), as `heading` gives them ----

// A site whose model inclination (about +64 deg, WMM2025) has the sign of the simulation's dip (+63 deg).
std::vector<std::string> site(std::vector<std::string> a) {
  a.insert(a.end(), {"--lat", "48.1", "--lon", "11.6", "--date", "2026.0"});
  return a;
}

std::size_t hint_count(const std::string& err) {
  std::size_t n = 0;
  for (auto p = err.find("maghead: hint: "); p != std::string::npos; p = err.find("maghead: hint: ", p + 1)) ++n;
  return n;
}

// A board mounted z-up (x forward, y left): its readings are the body's with y and z negated. Without
// --sensor-axes the AHRS runs consistently upside down (roll near 180 deg); the hint names the value, and with it
// the rows are the body-axes log's byte for byte (negation is exact). An accelerometer reporting gravity instead
// of specific force is told apart by the dip's sign at a site; a field norm given in uT for data in nT is named.
TEST(CliAhrsHints, ZUpBoardGravityInsteadOfSpecificForceAndNanoteslaAreNamed) {
  const auto d = slow_motion();
  TempFile body(make_csv(d, 1.0), "body.csv");
  const auto base = run_cli(site({"ahrs", "--input", body.path()}));
  ASSERT_EQ(base.code, 0) << base.err;
  EXPECT_EQ(hint_count(base.err), 0u) << base.err;

  const Vec3 flip(1.0, -1.0, -1.0);
  test::SimData z_up = d;
  for (auto& s : z_up.samples)
    for (Vec3* v : {&s.gyr_s, &s.acc_s, &s.mag_s}) *v = v->cwiseProduct(flip);
  TempFile up(make_csv(z_up, 1.0), "z_up.csv");
  const auto nosite = run_cli({"ahrs", "--input", up.path()});
  ASSERT_EQ(nosite.code, 0) << nosite.err;  // a hint never changes the exit code
  EXPECT_EQ(hint_count(nosite.err), 1u) << nosite.err;
  EXPECT_NE(nosite.err.find("roll is near 180 deg (beyond +/-90 deg) on 100 % of the rows"), std::string::npos)
      << nosite.err;
  EXPECT_NE(nosite.err.find("needs --sensor-axes x,-y,-z"), std::string::npos) << nosite.err;
  EXPECT_NE(nosite.err.find("gravity instead of specific force"), std::string::npos) << nosite.err;
  const auto at_site = run_cli(site({"ahrs", "--input", up.path()}));
  EXPECT_NE(at_site.err.find("with the dip of the right sign: a board mounted z-up needs --sensor-axes x,-y,-z"),
            std::string::npos)
      << at_site.err;
  for (const bool smooth : {false, true}) {
    std::vector<std::string> a = site({"ahrs", "--input", up.path(), "--sensor-axes", "x,-y,-z"});
    std::vector<std::string> b = site({"ahrs", "--input", body.path()});
    if (smooth) a.push_back("--smooth"), b.push_back("--smooth");
    const auto fixed = run_cli(a);
    ASSERT_EQ(fixed.code, 0) << fixed.err;
    EXPECT_EQ(hint_count(fixed.err), 0u) << fixed.err;
    EXPECT_EQ(fixed.out, smooth ? run_cli(b).out : base.out);
  }

  test::SimData gravity = d;
  for (auto& s : gravity.samples) s.acc_s = -s.acc_s;
  TempFile grav(make_csv(gravity, 1.0), "gravity.csv");
  const auto g = run_cli(site({"ahrs", "--input", grav.path(), "--smooth"}));
  ASSERT_EQ(g.code, 0) << g.err;
  EXPECT_EQ(hint_count(g.err), 1u) << g.err;
  EXPECT_NE(g.err.find("but the model's inclination at the site is +6"), std::string::npos) << g.err;
  EXPECT_NE(g.err.find("report gravity instead of specific force"), std::string::npos) << g.err;
  EXPECT_NE(g.err.find("negate ax,ay,az"), std::string::npos) << g.err;

  test::SimData nT = d;
  for (auto& s : nT.samples) s.mag_s *= 1000.0;
  TempFile nano(make_csv(nT, 1.0), "nT.csv");
  const auto n = run_cli({"ahrs", "--input", nano.path(), "--field-norm", "48"});
  ASSERT_EQ(n.code, 0) << n.err;
  EXPECT_EQ(hint_count(n.err), 1u) << n.err;
  EXPECT_NE(n.err.find("is ~1000x --field-norm (48): the data look like nT"), std::string::npos) << n.err;
  const auto learned = run_cli({"ahrs", "--input", nano.path()});  // no fixed reference: nothing to compare
  EXPECT_EQ(hint_count(learned.err), 0u) << learned.err;
}

// A shared file's first `rows` data rows with the gyro columns (1..3) multiplied by `factor`.
std::string scaled_copy(const std::string& path, double factor, std::size_t rows) {
  std::ifstream f(path);
  std::string line, out;
  std::getline(f, line);
  out = line + "\n";
  for (std::size_t i = 0; i < rows && std::getline(f, line); ++i) {
    auto v = test::split_csv_line(line);
    for (int k = 1; k <= 3; ++k) v[k] = num(factor * std::stod(v[k]));
    for (std::size_t k = 0; k < v.size(); ++k) out += (k ? "," : "") + v[k];
    out += "\n";
  }
  return out;
}

const char* const kBroadColumns =
    "gx=gyr_x_rad_s,gy=gyr_y_rad_s,gz=gyr_z_rad_s,ax=acc_x_m_s2,ay=acc_y_m_s2,az=acc_z_m_s2,mx=mag_x_uT,"
    "my=mag_y_uT,mz=mag_z_uT";

TEST(CliAhrsUnit, BroadTrialsPassInRadiansAndAreCaughtInTheWrongUnit) {
  const std::string dir = std::string(MAGHEAD_SHARED_DIR) + "/data/broad";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << dir << " absent";
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".csv") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  ASSERT_EQ(files.size(), 11u);
  for (const auto& f : files) {
    const std::string name = std::filesystem::path(f).filename().string();
    const auto base = [&](std::vector<std::string> extra, const std::string& input) {
      std::vector<std::string> a = {"ahrs", "--input", input, "--columns", kBroadColumns, "--json-summary"};
      a.insert(a.end(), extra.begin(), extra.end());
      return run_cli(a);
    };
    const auto ok = base({}, f);
    EXPECT_EQ(ok.code, 0) << name << ": " << ok.err;
    // deg/s numbers declared rad/s (the data converted to deg/s; the first 70 s): 57 times too much rotation,
    // even the bias at rest turns gravity and the field by tens of degrees per second.
    TempFile deg(scaled_copy(f, 1.0 / kRadPerDeg, 20000), "deg_" + name);
    const auto as_rad = base({}, deg.path());
    EXPECT_EQ(as_rad.code, 2) << name;
    EXPECT_NE(as_rad.err.find("use --gyro-unit deg/s"), std::string::npos) << name << ": " << as_rad.err;
    // rad/s declared deg/s: 57 times too little rotation. Trials 10 (slow translation) and 27 (phone vibration)
    // hardly turn (their field moves by less than the magnetometer noise within seconds): undecidable, nothing
    // said; every other trial is caught.
    const auto as_deg = base({"--gyro-unit", "deg/s"}, f);
    if (name.rfind("10_", 0) == 0 || name.rfind("27_", 0) == 0) {
      EXPECT_EQ(as_deg.code, 0) << name << ": " << as_deg.err;
    } else {
      EXPECT_EQ(as_deg.code, 2) << name;
      EXPECT_NE(as_deg.err.find("use --gyro-unit rad/s"), std::string::npos) << name << ": " << as_deg.err;
    }
  }
}

// BROAD 02 and 36 (the attached magnet) with their magnetometer columns as the MPU-9250's chip would report them
// (its x = the IMU's y, its y = the IMU's x, its z = the IMU's -z): caught, and the suggestion is the chip's axes.
TEST(CliAhrsUnit, BroadWithTheMagnetometerOfAnMpu9250IsCaught) {
  const std::string dir = std::string(MAGHEAD_SHARED_DIR) + "/data/broad";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << dir << " absent";
  for (const char* name : {"02_undisturbed_slow_rotation_B.csv", "36_disturbed_attached_magnet_5cm.csv"}) {
    std::ifstream f(dir + "/" + name);
    std::string line, csv;
    std::getline(f, line);
    csv = line + "\n";
    for (std::size_t i = 0; i < 40000 && std::getline(f, line); ++i) {
      auto v = test::split_csv_line(line);
      const std::string mx = v[7], my = v[8], mz = v[9];  // mag_x_uT, mag_y_uT, mag_z_uT
      v[7] = my;
      v[8] = mx;
      v[9] = num(-std::stod(mz));
      for (std::size_t k = 0; k < v.size(); ++k) csv += (k ? "," : "") + v[k];
      csv += "\n";
    }
    TempFile chip(csv, std::string("mpu_") + name);
    const auto r = run_cli({"ahrs", "--input", chip.path(), "--json-summary"});
    EXPECT_EQ(r.code, 2) << name;
    EXPECT_NE(r.err.find("use --mag-axes y,x,-z;"), std::string::npos) << name << ": " << r.err;
    const auto ok = run_cli({"ahrs", "--input", chip.path(), "--json-summary", "--mag-axes", "y,x,-z"});
    EXPECT_EQ(ok.code, 0) << name << ": " << ok.err;
  }
}

TEST(CliAhrsUnit, FusionLogInRadiansIsCaught) {
  const std::string path = std::string(MAGHEAD_SHARED_DIR) + "/data/fusion_sensor_data.csv";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " absent";
  const std::string cols =
      "t_s=Time (s),gx=Gyroscope X (deg/s),gy=Gyroscope Y (deg/s),gz=Gyroscope Z (deg/s),ax=Accelerometer X (g),"
      "ay=Accelerometer Y (g),az=Accelerometer Z (g),mx=Magnetometer X (uT),my=Magnetometer Y (uT),"
      "mz=Magnetometer Z (uT)";
  // Declared rad/s against the columns' names: used as declared (with a warning), and the check catches it.
  const auto wrong = run_cli({"ahrs", "--input", path, "--columns", cols, "--gyro-unit", "rad/s", "--json-summary"});
  EXPECT_EQ(wrong.code, 2);
  EXPECT_NE(wrong.err.find("the gyro columns' names say deg/s"), std::string::npos) << wrong.err;
  EXPECT_NE(wrong.err.find("use --gyro-unit deg/s"), std::string::npos) << wrong.err;
  const auto ok = run_cli({"ahrs", "--input", path, "--columns", cols, "--gyro-unit", "deg/s", "--json-summary"});
  EXPECT_EQ(ok.code, 0) << ok.err;
  // Without --gyro-unit the names' deg/s is used.
  const auto named = run_cli({"ahrs", "--input", path, "--columns", cols, "--json-summary"});
  EXPECT_EQ(named.code, 0) << named.err;
}

// A live input (a pipe): the result row of the first input row comes while the pipe is still open.
TEST(CliAhrsUnit, LiveInputRowsAreAnsweredAsTheyArrive) {
  // The header and the first row must come while the input is still open.
  const auto live = test::run_live(MAGHEAD_BINARY, {"ahrs", "--input", "-", "--declination-deg", "1"},
                                   "t_s,gx,gy,gz,ax,ay,az,mx,my,mz\n0,0,0,0,0,0,-9.80665,20,0,40\n", 2);
  EXPECT_EQ(std::count(live.out.begin(), live.out.end(), '\n'), 2) << live.out;
  EXPECT_NE(live.out.find("\n0,"), std::string::npos) << live.out;
  EXPECT_TRUE(WIFEXITED(live.exit_status) && WEXITSTATUS(live.exit_status) == 0) << live.exit_status;
}

}  // namespace
}  // namespace maghead
