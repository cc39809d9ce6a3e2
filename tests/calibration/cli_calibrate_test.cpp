// `maghead calibrate` through the CLI library, in-process: simulated CSV files, bad input, refusal, the Fusion log.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "level_swing.hpp"
#include "maghead/calibration.hpp"
#include "maghead/calibration_io.hpp"
#include "maghead/conventions.hpp"
#include "maghead/field.hpp"
#include "maghead/geomag.hpp"
#include "simulate.hpp"
#include "test_support.hpp"

namespace maghead::test {
namespace {

const Vec3 kField_n = field_ned(48.0, deg_to_rad(3.0), deg_to_rad(65.0));
const Vec3 kHardIron(-4.0, 9.0, 2.5);
Mat3 soft_iron_M() {
  Mat3 M;
  M << 0.03, -0.01, 0.0, -0.01, -0.02, 0.01, 0.0, 0.01, 0.04;
  return M;
}

// A CSV with extra columns, the magnetometer columns out of order, each value held for `hold` rows and
// the attitude in degrees.
std::string recording_csv(const Recording& rec, int hold = 1) {
  std::string s = "t,mz,roll_deg,my,pitch_deg,mx,yaw_deg\n";
  int row = 0;
  for (std::size_t i = 0; i < rec.m_m_b.size(); ++i) {
    const Vec3& m = rec.m_m_b[i];
    const Euler e = euler_from_dcm(rec.C_b_n[i]).euler;
    for (int k = 0; k < hold; ++k)
      s += fmt::format("{},{},{},{},{},{},{}\n", 0.01 * row++, m.z(), rad_to_deg(e.roll_rad), m.y(),
                       rad_to_deg(e.pitch_rad), m.x(), rad_to_deg(e.yaw_rad));
  }
  return s;
}

Recording uniform_recording(std::size_t n = 1500, double sigma = 0.1) {
  return simulate_uniform(n, kField_n, kHardIron, soft_iron_M(), sigma, 77);
}

// Hard iron: sigma sqrt(3/N) per axis (see calibration_test.cpp), 5 of them, N = 1500, sigma = 0.1 uT.
constexpr double kHardIronTol_uT = 5.0 * 0.1 * 0.0447;

TEST(CliCalibrate, JsonAndOutputFileAreTheLoadableCalibration) {
  TempFile in(recording_csv(uniform_recording(), 4), "rec.csv");
  const std::string out_path = in.dir() + "/cal.json";
  const auto r = run_cli({"calibrate", "--input", in.path(), "--field-magnitude", fmt::format("{}", kField_n.norm()),
                          "--json", "--output", out_path});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(j["method"], "ellipsoid");
  EXPECT_EQ(j["repeated_rows_removed"].get<int>(), 3 * 1500);  // each value held for 4 rows
  EXPECT_EQ(j["samples_used"].get<int>() + j["outliers"].get<int>(), 1500);
  const MagCalibration cal = load_calibration_file(out_path);
  EXPECT_LT((cal.hard_iron_s - kHardIron).cwiseAbs().maxCoeff(), kHardIronTol_uT);
  EXPECT_LT((cal.W - (Mat3::Identity() + soft_iron_M())).norm() / cal.W.norm(), 1e-3);
  EXPECT_NE(r.err.find("4500 repeated magnetometer rows removed"), std::string::npos) << r.err;
}

TEST(CliCalibrate, TableNamesEveryFigure) {
  TempFile in(recording_csv(uniform_recording()), "rec.csv");
  const auto r = run_cli({"calibrate", "--input", in.path(), "--model", "diagonal"});
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* s : {"hard iron b_m", "soft iron W", "correction W^-1", "field magnitude F", "fitted, det W = 1",
                        "residual RMS", "fit error", "coverage", "condition number", "expected heading error"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
}

TEST(CliCalibrate, AttitudeAidedWithFieldNed) {
  TempFile in(recording_csv(uniform_recording()), "rec.csv");
  const auto r = run_cli({"calibrate", "--input", in.path(), "--model", "attitude-aided", "--field-ned",
                          fmt::format("{},{},{}", kField_n.x(), kField_n.y(), kField_n.z()), "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const MagCalibration cal = calibration_from_json(nlohmann::json::parse(r.out), "stdout");
  // The CSV carries the attitude to ~15 significant digits: the fit sees the simulated attitudes.
  const double tol_W = 5.0 * 0.1 / (kField_n.norm() * std::sqrt(1500 / 3.0));
  EXPECT_LT((cal.W - (Mat3::Identity() + soft_iron_M())).cwiseAbs().maxCoeff(), tol_W);
}

TEST(CliCalibrate, GeomagneticReferenceMagnitudeInMicrotesla) {
  // --lat/--lon/--date take F from the geomagnetic model (nT) and divide by 1000: the data are taken as uT.
  const auto model = geomag::resolve_model(std::string(geomag::kDefaultModel));
  const geomag::FieldPoint fp = geomag::evaluate(*model, 52.5, 13.3, 0.0, geomag::parse_date("2026-03-01", ""));
  TempFile in(recording_csv(uniform_recording()), "rec.csv");
  // --model ellipsoid: the simulated attitudes belong to another field than the model's (the default would take
  // the attitude-aided fit, the file having attitude columns and the model giving a nav-frame field).
  const auto r = run_cli({"calibrate", "--input", in.path(), "--lat", "52.5", "--lon", "13.3", "--date", "2026-03-01",
                          "--model", "ellipsoid", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_DOUBLE_EQ(j["field_magnitude"].get<double>(), fp.F_nT / 1000.0);
  // The heading error's residual part uses the model's horizontal field H.
  EXPECT_NEAR(j["heading_error_residual_deg"].get<double>(),
              rad_to_deg(std::atan(j["residual_rms"].get<double>() / (fp.H_nT / 1000.0))), 1e-12);
}

TEST(CliCalibrate, ColumnsMapping) {
  std::string csv = "Time (s),Magnetometer X (uT),Magnetometer Y (uT),Magnetometer Z (uT)\n";
  const Recording rec = uniform_recording(300);
  for (const Vec3& m : rec.m_m_b) csv += fmt::format("0,{},{},{}\n", m.x(), m.y(), m.z());
  TempFile in(csv, "rec.csv");
  const auto r = run_cli({"calibrate", "--input", in.path(), "--columns",
                          "mx=Magnetometer X (uT),my=Magnetometer Y (uT),mz=Magnetometer Z (uT)", "--json"});
  EXPECT_EQ(r.code, 0) << r.err;
}

// One bad-row policy for every command (issue 14 item 7): reported FILE:LINE: reason, counted, the result of the
// good rows written, exit 2 at the end.
TEST(CliCalibrate, BadRowsAreReportedWithTheirLineSkippedAndExit2AfterTheResult) {
  std::string csv = recording_csv(uniform_recording(300));
  csv += "9,1,2,abc,3,4,5\n9,1,2,3\n";  // line 302: not a number; line 303: missing fields
  TempFile in(csv, "rec.csv");
  const auto r = run_cli({"calibrate", "--input", in.path(), "--json"});
  ASSERT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["status"], "ok");  // the result of the good rows is written
  EXPECT_NE(r.err.find("rec.csv:302: column 'my': not a number ('abc') (row skipped)"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("rec.csv:303: expected 7 fields, got 4 (row skipped)"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("2 bad rows skipped"), std::string::npos) << r.err;
}

TEST(CliCalibrate, BadInputExits2) {
  TempFile in(recording_csv(uniform_recording(100)), "rec.csv");
  TempFile no_mag("a,b\n1,2\n", "nomag.csv");
  const std::vector<std::vector<std::string>> cases = {
      {"calibrate", "--input", in.dir() + "/absent.csv"},
      {"calibrate", "--input", no_mag.path()},
      {"calibrate", "--input", in.path(), "--model", "cube"},
      {"calibrate", "--input", in.path(), "--field-magnitude", "-3"},
      {"calibrate", "--input", in.path(), "--field-ned", "1,2"},
      {"calibrate", "--input", in.path(), "--field-ned", "1,x,2"},
      {"calibrate", "--input", in.path(), "--field-magnitude", "40", "--field-ned", "20,0,40"},
      {"calibrate", "--input", in.path(), "--model", "attitude-aided"},
      {"calibrate", "--input", in.path(), "--robust", "tukey"},
      {"calibrate", "--input", in.path(), "--lat", "52"},
      {"calibrate", "--input", in.path(), "--columns", "mx"},
      {"calibrate"},
  };
  for (const auto& args : cases) {
    const auto r = run_cli(args);
    EXPECT_EQ(r.code, 2) << args.back() << ": " << r.err;
    EXPECT_EQ(r.out, "");
    EXPECT_NE(r.err.find("maghead:"), std::string::npos);
  }
}

TEST(CliCalibrate, RefusalExits3WithTheReasonAndNoOutputFile) {
  // Level yaw-only swing.
  const Recording rec = simulate(500, kField_n, kHardIron, soft_iron_M(), 0.1, 5, [](std::mt19937_64& g) {
    return Euler{0.0, 0.0, std::uniform_real_distribution<double>(0.0, kTwoPi)(g)};
  });
  TempFile in(recording_csv(rec), "rec.csv");
  const std::string out_path = in.dir() + "/cal.json";
  // Forced: by default the level swing (attitudes level, directions in a plane) takes the horizontal model.
  const auto r = run_cli({"calibrate", "--input", in.path(), "--model", "ellipsoid", "--json", "--output", out_path});
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("calibration refused: rotation about one axis only"), std::string::npos) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "refused");
  EXPECT_FALSE(j.contains("hard_iron"));
  EXPECT_FALSE(std::filesystem::exists(out_path));
}

TEST(CliCalibrate, TooFewSamplesSuggestsTheSimplerModel) {
  TempFile in(recording_csv(uniform_recording(20)), "rec.csv");
  const auto r = run_cli({"calibrate", "--input", in.path()});
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("the data support --model diagonal"), std::string::npos) << r.err;
}

// The x-io Fusion example log: partly calibrated, magnetometer held between ~20 Hz updates, no truth. Its
// rotations cover 23 % of the sphere of directions and the least-squares quadric through it is not an ellipsoid:
// the ellipsoid model is refused and the sphere suggested. The sphere fit must meet the acceptance: a
// residual well below the raw spread (at least a factor 2) and a field of about 40 uT. Figures in
// docs/calibration.md.
const char* kFusionColumns = "mx=Magnetometer X (uT),my=Magnetometer Y (uT),mz=Magnetometer Z (uT)";

TEST(CliCalibrate, FusionSensorDataRefusesTheEllipsoidAndSuggestsTheSphere) {
  const std::string path = shared_file("data/fusion_sensor_data.csv");
  if (path.empty()) GTEST_SKIP() << "../shared/data/fusion_sensor_data.csv is absent";
  const auto r = run_cli({"calibrate", "--input", path, "--columns", kFusionColumns});
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("the data support --model sphere"), std::string::npos) << r.err;
}

TEST(CliCalibrate, FusionSensorDataCalibratesWithTheSphere) {
  const std::string path = shared_file("data/fusion_sensor_data.csv");
  if (path.empty()) GTEST_SKIP() << "../shared/data/fusion_sensor_data.csv is absent";
  // The log's accelerometer columns ("Accelerometer X (g)", ...) are recognised by name, and with them the dip's
  // consistency over heading sectors is checked: the sphere fit of this 22 % coverage makes it worse (3.3 -> 7.9
  // deg), so the result is refused as poor (exit 3); --accept-poor writes it.
  const auto poor = run_cli({"calibrate", "--input", path, "--columns", kFusionColumns, "--model", "sphere", "--json"});
  EXPECT_EQ(poor.code, 3) << poor.err;
  EXPECT_NE(poor.err.find("ax='Accelerometer X (g)'"), std::string::npos) << poor.err;
  EXPECT_NE(poor.err.find("the dip less consistent"), std::string::npos) << poor.err;
  const auto r = run_cli(
      {"calibrate", "--input", path, "--columns", kFusionColumns, "--model", "sphere", "--json", "--accept-poor"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_LT(j["residual_rms"].get<double>(), 0.5 * j["raw_residual_rms"].get<double>());
  EXPECT_NEAR(j["field_magnitude"].get<double>(), 40.0, 3.0);
  EXPECT_EQ(j["repeated_rows_removed"].get<int>(), 13514 - 2669);  // 2669 magnetometer updates in 13514 rows
}

// ---- issue 14 item 2: the default fit is chosen from the input ----

TEST(CliCalibrate, AttitudeColumnsAndFieldNedChooseTheAttitudeAidedFit) {
  TempFile in(recording_csv(uniform_recording()), "rec.csv");
  const auto r = run_cli({"calibrate", "--input", in.path(), "--field-ned",
                          fmt::format("{},{},{}", kField_n.x(), kField_n.y(), kField_n.z()), "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["method"], "attitude-aided");
  EXPECT_NE(j["model_selection"].get<std::string>().find("attitude columns"), std::string::npos);
  // The full, non-symmetric W; no note that the rotation is unobservable.
  for (const auto& n : j["notes"]) EXPECT_EQ(n.get<std::string>().find("not observable"), std::string::npos) << n;
  const auto t = run_cli({"calibrate", "--input", in.path(), "--field-ned",
                          fmt::format("{},{},{}", kField_n.x(), kField_n.y(), kField_n.z())});
  EXPECT_NE(t.out.find("model chosen"), std::string::npos) << t.out;
  // --model still forces a fit.
  const auto f = run_cli({"calibrate", "--input", in.path(), "--model", "ellipsoid", "--field-ned",
                          fmt::format("{},{},{}", kField_n.x(), kField_n.y(), kField_n.z()), "--json"});
  ASSERT_EQ(f.code, 0) << f.err;
  EXPECT_EQ(nlohmann::json::parse(f.out)["method"], "ellipsoid");
}

TEST(CliCalibrate, JsonCarriesTheParameterSigmas) {
  TempFile in(recording_csv(uniform_recording()), "rec.csv");
  const auto r =
      run_cli({"calibrate", "--input", in.path(), "--field-magnitude", fmt::format("{}", kField_n.norm()), "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["hard_iron_sigma"].size(), 3U);
  // Uniform attitudes, white noise 0.1 uT, N = 1500: sigma of each hard-iron axis ~ 0.1 sqrt(3 / N) = 0.0045 uT
  // (the per-axis information of a sphere fit is N / 3); within a factor 2 either way.
  const double expected = 0.1 * std::sqrt(3.0 / 1500.0);
  for (const auto& s : j["hard_iron_sigma"]) {
    EXPECT_GT(s.get<double>(), 0.5 * expected);
    EXPECT_LT(s.get<double>(), 2.0 * expected);
  }
  ASSERT_EQ(j["soft_iron_sigma"].size(), 3U);
}

// ---- issue 16: the level swing ----

// A vehicle's level swing as a CSV: t_s, the magnetometer, the accelerometer (g) and the true heading, passed
// through by `heading`.
std::string level_swing_csv(const LevelSwing& s) {
  std::string csv = "t_s,mx,my,mz,ax,ay,az,true_yaw_deg\n";
  for (std::size_t i = 0; i < s.m_m_b.size(); ++i)
    csv += fmt::format("{},{},{},{},{},{},{},{}\n", 0.1 * static_cast<double>(i), s.m_m_b[i].x(), s.m_m_b[i].y(),
                       s.m_m_b[i].z(), s.f_b[i].x(), s.f_b[i].y(), s.f_b[i].z(), rad_to_deg(s.yaw_rad[i]));
  return csv;
}

// Issue 16 target: roll and pitch within 2 deg, hard iron of several uT, 0.1 uT noise. The default calibrate
// gives the horizontal hard iron within 0.1 uT, and heading with that calibration is within 0.5 deg rms of truth.
TEST(CliCalibrate, LevelSwingDefaultsToTheHorizontalModelAndHeadingUsesIt) {
  const double D_deg = 3.0;  // kField_n's declination
  const Vec3 b(6.0, -4.5, 3.0);
  Mat3 M = Mat3::Zero();
  M(0, 0) = 0.04, M(1, 1) = -0.02, M(0, 1) = M(1, 0) = 0.015;
  const LevelSwing s = simulate_level_swing(3000, kField_n, b, M, 0.1, deg_to_rad(2.0), 77);
  TempFile in(level_swing_csv(s), "swing.csv");
  const std::string cal_path = in.dir() + "/cal.json";
  const auto r = run_cli({"calibrate", "--input", in.path(), "--json", "--output", cal_path});
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["method"], "horizontal");
  EXPECT_EQ(j["status"], "ok");
  EXPECT_NE(j["model_selection"].get<std::string>().find("level swing"), std::string::npos);
  constexpr double kSwingHardIronTol_uT = 0.1;  // the target
  EXPECT_NEAR(j["hard_iron"][0].get<double>(), b.x(), kSwingHardIronTol_uT);
  EXPECT_NEAR(j["hard_iron"][1].get<double>(), b.y(), kSwingHardIronTol_uT);
  EXPECT_NEAR(j["hard_iron"][2].get<double>(), 0.0, 0.02);  // unobservable, kept 0 along the mean vertical
  EXPECT_TRUE(j.contains("deviation"));
  bool said = false;
  for (const auto& n : j["notes"]) said = said || n.get<std::string>().find("vertical hard iron") != std::string::npos;
  EXPECT_TRUE(said);

  const std::string out_path = in.dir() + "/heading.csv";
  const auto h = run_cli({"heading", "--input", in.path(), "--calibration", cal_path, "--declination-deg",
                          fmt::format("{}", D_deg), "--output", out_path});
  ASSERT_EQ(h.code, 0) << h.err;
  std::istringstream lines(read_file(out_path));
  std::string line;
  std::getline(lines, line);
  const auto header = [&] {
    std::vector<std::string> cols;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cols.push_back(c);
    return cols;
  }();
  const auto col = [&](const char* name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  const std::size_t ch = col("true_heading_deg"), ct = col("true_yaw_deg");
  ASSERT_LT(ch, header.size());
  ASSERT_LT(ct, header.size());
  double sum2 = 0.0;
  int n = 0;
  while (std::getline(lines, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
    const double e = std::remainder(std::stod(f[ch]) - std::stod(f[ct]), 360.0);
    sum2 += e * e;
    ++n;
  }
  ASSERT_EQ(n, 3000);
  constexpr double kHeadingRmsTol_deg = 0.5;  // the target
  EXPECT_LT(std::sqrt(sum2 / n), kHeadingRmsTol_deg);

  // The table prints the deviation curve before and after.
  const auto t = run_cli({"calibrate", "--input", in.path()});
  ASSERT_EQ(t.code, 0) << t.err;
  for (const char* k : {"deviation curve", "before (raw)", "after", "hard iron 1-sigma", "not observable"})
    EXPECT_NE(t.out.find(k), std::string::npos) << k << "\n" << t.out;
}

// The same level swing on a board mounted z-up (its sensor axes turned half a turn about x: y and z of every
// reading reversed, the accelerometer reading +1 g on z). The hard iron is fitted in the mean level frame, so the
// fit is the same: (bx, -by) in these axes, within the 0.1 uT. (The fit once took its parameters as body x,
// y in the cost and as level-frame ones in the result: a z-up board got by with the wrong sign and a poor status.)
TEST(CliCalibrate, LevelSwingOfAZUpBoardFitsTheSameHardIron) {
  const Vec3 b(6.0, -4.5, 3.0);
  Mat3 M = Mat3::Zero();
  M(0, 0) = 0.04, M(1, 1) = -0.02, M(0, 1) = M(1, 0) = 0.015;
  LevelSwing s = simulate_level_swing(3000, kField_n, b, M, 0.1, deg_to_rad(2.0), 77);
  const Mat3 flip = Vec3(1.0, -1.0, -1.0).asDiagonal();
  for (auto& m : s.m_m_b) m = flip * m;
  for (auto& f : s.f_b) f = flip * f;
  TempFile in(level_swing_csv(s), "zup.csv");
  const auto r = run_cli({"calibrate", "--input", in.path(), "--json"});
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["method"], "horizontal");
  EXPECT_EQ(j["status"], "ok");
  constexpr double kSwingHardIronTol_uT = 0.1;  // the target
  EXPECT_NEAR(j["hard_iron"][0].get<double>(), b.x(), kSwingHardIronTol_uT);
  EXPECT_NEAR(j["hard_iron"][1].get<double>(), -b.y(), kSwingHardIronTol_uT);
  EXPECT_NEAR(j["hard_iron"][2].get<double>(), 0.0, 0.02);  // unobservable, kept 0 along the mean vertical
}

// The level swing logged by a magnetometer chip with axes of its own (sensor x, y, z = its y, x, -z). The horizontal
// fit needs the accelerometer's down direction, which --mag-axes turns into the chip's axes: the fit is the same
// problem in permuted coordinates, so its hard iron is the sensor-axes fit's, permuted (to the solver's rounding),
// in the chip's axes as the file's columns are; and heading with that calibration and the same --mag-axes gives the
// sensor-axes run's headings.
TEST(CliCalibrate, MagAxesFitsInTheMagnetometersOwnAxes) {
  const Vec3 b(6.0, -4.5, 3.0);
  Mat3 M = Mat3::Zero();
  M(0, 0) = 0.04, M(1, 1) = -0.02, M(0, 1) = M(1, 0) = 0.015;
  const LevelSwing s = simulate_level_swing(3000, kField_n, b, M, 0.1, deg_to_rad(2.0), 77);
  TempFile in(level_swing_csv(s), "swing.csv");
  TempFile chip(test::with_mag_axes_columns(level_swing_csv(s), "y,x,-z"), "chip.csv");
  const std::string cal_s = in.dir() + "/cal_s.json", cal_m = chip.dir() + "/cal_m.json";
  const auto rs = run_cli({"calibrate", "--input", in.path(), "--json", "--output", cal_s});
  const auto rm = run_cli({"calibrate", "--input", chip.path(), "--json", "--output", cal_m, "--mag-axes", "y,x,-z"});
  ASSERT_EQ(rs.code, 0) << rs.err;
  ASSERT_EQ(rm.code, 0) << rm.err;
  const auto js = nlohmann::json::parse(rs.out), jm = nlohmann::json::parse(rm.out);
  EXPECT_EQ(jm["method"], js["method"]);
  const Mat3 C_m_s = parse_mag_axes("y,x,-z").C_s_m.transpose();
  const Vec3 b_s(js["hard_iron"][0].get<double>(), js["hard_iron"][1].get<double>(), js["hard_iron"][2].get<double>());
  const Vec3 b_m = C_m_s * b_s;
  constexpr double kSameFitTol_uT = 1e-6;  // one problem in permuted coordinates: the solvers' rounding only
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(jm["hard_iron"][std::size_t(k)].get<double>(), b_m(k), kSameFitTol_uT) << k;
  const auto hs = run_cli({"heading", "--input", in.path(), "--calibration", cal_s});
  const auto hm = run_cli({"heading", "--input", chip.path(), "--calibration", cal_m, "--mag-axes", "y,x,-z"});
  ASSERT_EQ(hs.code, 0) << hs.err;
  ASSERT_EQ(hm.code, 0) << hm.err;
  std::istringstream ls(hs.out), lm(hm.out);
  std::string a, c;
  std::getline(ls, a);
  std::getline(lm, c);
  ASSERT_EQ(a, c);
  const std::vector<std::string> header = test::split_csv_line(a);
  const auto col =
      static_cast<std::size_t>(std::find(header.begin(), header.end(), "true_heading_deg") - header.begin());
  ASSERT_LT(col, header.size());
  constexpr double kSameHeadingTol_deg = 1e-6;  // kSameFitTol_uT in a 20 uT horizontal field: 3e-6 rad at most
  std::size_t rows = 0;
  while (std::getline(ls, a) && std::getline(lm, c)) {
    EXPECT_NEAR(std::stod(test::split_csv_line(a)[col]), std::stod(test::split_csv_line(c)[col]), kSameHeadingTol_deg);
    ++rows;
  }
  EXPECT_EQ(rows, 3000u);
  // Without --mag-axes the swing's tilts (2 deg) level the wrong axes of the readings: the calibrated dip spread
  // stays at the tilts' scale instead of the noise's (0.17 deg with the mapping).
  const auto unmapped = nlohmann::json::parse(run_cli({"calibrate", "--input", chip.path(), "--json"}).out);
  const double mapped_spread = jm["consistency"]["dip_spread_after_deg"].get<double>();
  EXPECT_GT(unmapped["consistency"]["dip_spread_after_deg"].get<double>(), 3.0 * mapped_spread);
}

// A hand-turned recording with the accelerometer (the down direction of each attitude) and the magnetometer of a
// chip with axes of its own (the MPU-9250's: sensor x, y, z = its y, x, -z). The ellipsoid fit does not depend on
// the axes, but the calibrated field's angle to gravity does: it spreads over tens of degrees with the axes as
// given and stays at the noise's level (0.1 uT in 48: a tenth of a degree) with the right ones, which the hint
// names; with --mag-axes given, no hint and the same fit.
TEST(CliCalibrate, AMagnetometerChipsAxesAreNamedByTheDipsSteadiness) {
  const Recording rec = uniform_recording();
  const Mat3 C_m_s = parse_mag_axes("y,x,-z").C_s_m.transpose();
  std::string csv = "mx,my,mz,ax,ay,az\n";
  for (std::size_t i = 0; i < rec.m_m_b.size(); ++i) {
    const Vec3 m = C_m_s * rec.m_m_b[i], f = -(rec.C_b_n[i] * Vec3(0.0, 0.0, 1.0));  // f_b = C_b_n (0, 0, -1 g)
    csv += fmt::format("{},{},{},{},{},{}\n", m.x(), m.y(), m.z(), f.x(), f.y(), f.z());
  }
  TempFile in(csv, "chip.csv");
  const auto r = run_cli({"calibrate", "--input", in.path(), "--model", "ellipsoid", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("hint: the calibrated field's angle to gravity"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("give --mag-axes y,x,-z to heading and ahrs (this fit holds as it is"), std::string::npos)
      << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["mag_axes_fit"], "y,x,-z");
  EXPECT_GT(j["consistency"]["dip_spread_after_deg"].get<double>(), 4.0 * maghead::kAxesFitMinSpread_deg);
  constexpr double kNoiseDip_deg = 0.5;  // 0.1 uT across 48 uT is 0.12 deg; levelling is exact here
  EXPECT_LT(j["consistency"]["axes_fit"]["dip_spread_deg"].get<double>(), kNoiseDip_deg);
  EXPECT_NEAR(j["consistency"]["axes_fit"]["mean_dip_deg"].get<double>(), 65.0, 1.0);  // kField_n's dip
  const auto mapped =
      run_cli({"calibrate", "--input", in.path(), "--model", "ellipsoid", "--json", "--mag-axes", "y,x,-z"});
  ASSERT_EQ(mapped.code, 0) << mapped.err;
  EXPECT_EQ(mapped.err.find("hint: the calibrated field's angle"), std::string::npos) << mapped.err;
  const auto jm = nlohmann::json::parse(mapped.out);
  EXPECT_FALSE(jm.contains("mag_axes_fit"));
  EXPECT_LT(jm["consistency"]["dip_spread_after_deg"].get<double>(), kNoiseDip_deg);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(jm["hard_iron"][std::size_t(k)], j["hard_iron"][std::size_t(k)]) << k;
}

// The calibration file carries the hint (mag_axes_fit): heading and ahrs read it (an unknown key was refused
// before) and repeat the hint while --mag-axes is neither that mapping nor its mirror image.
TEST(CliCalibrate, TheFileOfAChipsCalibrationNamesItsAxesToHeadingAndAhrs) {
  const Recording rec = uniform_recording();
  const Mat3 C_m_s = parse_mag_axes("y,x,-z").C_s_m.transpose();
  std::string csv = "mx,my,mz,ax,ay,az\n";
  for (std::size_t i = 0; i < rec.m_m_b.size(); ++i) {
    const Vec3 m = C_m_s * rec.m_m_b[i], f = -(rec.C_b_n[i] * Vec3(0.0, 0.0, 1.0));
    csv += fmt::format("{},{},{},{},{},{}\n", m.x(), m.y(), m.z(), f.x(), f.y(), f.z());
  }
  TempFile in(csv, "chip.csv");
  const std::string cal = in.dir() + "/cal.json";
  const auto r = run_cli({"calibrate", "--input", in.path(), "--model", "ellipsoid", "--output", cal});
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_EQ(read_calibration_file(cal).mag_axes_fit, std::optional<std::string>("y,x,-z"));
  const std::string hint = "calibrate found the dip steadiest with the magnetometer's axes taken as y,x,-z";
  const auto h = run_cli({"heading", "--input", in.path(), "--calibration", cal});
  ASSERT_EQ(h.code, 0) << h.err;
  EXPECT_NE(h.err.find(hint), std::string::npos) << h.err;
  EXPECT_NE(h.err.find("give --mag-axes y,x,-z"), std::string::npos) << h.err;
  for (const char* axes : {"y,x,-z", "-y,-x,z"}) {  // the mapping, and its mirror (the dip's sign)
    const auto m = run_cli({"heading", "--input", in.path(), "--calibration", cal, "--mag-axes", axes});
    ASSERT_EQ(m.code, 0) << m.err;
    EXPECT_EQ(m.err.find(hint), std::string::npos) << axes << ": " << m.err;
  }
  // ahrs reads the same file (its rate and gyro columns given: the hint comes before any row is read).
  std::string ahrs_csv = "gx,gy,gz,ax,ay,az,mx,my,mz\n";
  const Vec3 f0 = -(rec.C_b_n[0] * Vec3(0.0, 0.0, 1.0)), m0 = C_m_s * rec.m_m_b[0];
  for (int i = 0; i < 200; ++i)
    ahrs_csv += fmt::format("0,0,0,{},{},{},{},{},{}\n", f0.x(), f0.y(), f0.z(), m0.x(), m0.y(), m0.z());
  TempFile still(ahrs_csv, "still.csv");
  const auto a = run_cli({"ahrs", "--input", still.path(), "--rate-hz", "100", "--calibration", cal});
  ASSERT_EQ(a.code, 0) << a.err;
  EXPECT_NE(a.err.find(hint), std::string::npos) << a.err;
}

// heading finds a chip's axes by itself, from the dip's steadiness over the run (with the accelerometer): the
// calibration here has no mag_axes_fit (made with --mag-axes, the same fit), so the hint is the run's own.
TEST(CliCalibrate, HeadingNamesAChipsAxesFromTheDipsSteadiness) {
  const Recording rec = uniform_recording();
  const Mat3 C_m_s = parse_mag_axes("y,x,-z").C_s_m.transpose();
  std::string chip_csv = "mx,my,mz,ax,ay,az\n", sensor_csv = chip_csv;
  for (std::size_t i = 0; i < rec.m_m_b.size(); ++i) {
    const Vec3 m = C_m_s * rec.m_m_b[i], f = -(rec.C_b_n[i] * Vec3(0.0, 0.0, 1.0));
    chip_csv += fmt::format("{},{},{},{},{},{}\n", m.x(), m.y(), m.z(), f.x(), f.y(), f.z());
    const Vec3& ms = rec.m_m_b[i];
    sensor_csv += fmt::format("{},{},{},{},{},{}\n", ms.x(), ms.y(), ms.z(), f.x(), f.y(), f.z());
  }
  TempFile chip(chip_csv, "chip.csv"), sensor(sensor_csv, "sensor.csv");
  const std::string cal = chip.dir() + "/cal.json";
  ASSERT_EQ(
      run_cli({"calibrate", "--input", chip.path(), "--model", "ellipsoid", "--mag-axes", "y,x,-z", "--output", cal})
          .code,
      0);
  ASSERT_FALSE(read_calibration_file(cal).mag_axes_fit);
  const std::string hint = "hint: the calibrated field's angle to gravity (the dip) spreads over";
  const auto h = run_cli({"heading", "--input", chip.path(), "--calibration", cal});
  ASSERT_EQ(h.code, 0) << h.err;
  EXPECT_NE(h.err.find(hint), std::string::npos) << h.err;
  EXPECT_NE(h.err.find("give --mag-axes y,x,-z"), std::string::npos) << h.err;
  const std::size_t at = h.err.find("mean dip ");
  ASSERT_NE(at, std::string::npos) << h.err;
  EXPECT_NEAR(std::stod(h.err.substr(at + 9)), 65.0, 0.5) << h.err;  // kField_n's dip; 0.1 uT noise: 0.01 deg
  const auto m = run_cli({"heading", "--input", chip.path(), "--calibration", cal, "--mag-axes", "y,x,-z"});
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_EQ(m.err.find(hint), std::string::npos) << m.err;
  // The same readings in the sensor's axes, calibrated there: nothing to say.
  const std::string cal_s = chip.dir() + "/cal_s.json";
  ASSERT_EQ(run_cli({"calibrate", "--input", sensor.path(), "--model", "ellipsoid", "--output", cal_s}).code, 0);
  const auto s = run_cli({"heading", "--input", sensor.path(), "--calibration", cal_s});
  ASSERT_EQ(s.code, 0) << s.err;
  EXPECT_EQ(s.err.find(hint), std::string::npos) << s.err;
}

TEST(CliCalibrate, ForcedHorizontalNeedsTheAccelerometer) {
  TempFile in("mx,my,mz\n1,2,3\n", "rec.csv");
  const auto r = run_cli({"calibrate", "--input", in.path(), "--model", "horizontal"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("ax, ay, az"), std::string::npos) << r.err;
}

// ---- issue 16: poor calibrations ----

TEST(CliCalibrate, PoorExits3UnlessAccepted) {
  // Well-spread directions but 10 uT of noise on 100 samples: the hard-iron sigma (~1.7 uT per axis) is far above
  // 5 % of H = 20 uT.
  const Recording rec = simulate_uniform(100, Vec3(20.0, 0.0, 46.0), Vec3(1, 2, 3), Mat3::Zero(), 10.0, 3);
  std::string csv = "mx,my,mz\n";
  for (const Vec3& m : rec.m_m_b) csv += fmt::format("{},{},{}\n", m.x(), m.y(), m.z());
  TempFile in(csv, "rec.csv");
  const std::string out_path = in.dir() + "/cal.json";
  const auto r = run_cli({"calibrate", "--input", in.path(), "--model", "sphere", "--field-ned", "20,0,46", "--json",
                          "--output", out_path});
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("calibration poor"), std::string::npos) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "poor");
  EXPECT_NE(j["reason"].get<std::string>().find("poorly determined"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(out_path));
  const auto a = run_cli({"calibrate", "--input", in.path(), "--model", "sphere", "--field-ned", "20,0,46",
                          "--accept-poor", "--output", out_path});
  EXPECT_EQ(a.code, 0) << a.err;
  ASSERT_TRUE(std::filesystem::exists(out_path));
  EXPECT_NO_THROW((void)load_calibration_file(out_path));  // heading reads a poor calibration written on request
}

// ---- issue 14 item 8: unit hint ----

TEST(CliCalibrate, NanoteslaDataAgainstTheModelGetAHint) {
  const Recording rec = uniform_recording(300);
  std::string csv = "mx,my,mz\n";
  for (const Vec3& m : rec.m_m_b) csv += fmt::format("{},{},{}\n", 1000.0 * m.x(), 1000.0 * m.y(), 1000.0 * m.z());
  TempFile in(csv, "rec.csv");
  const auto r = run_cli({"calibrate", "--input", in.path(), "--lat", "48", "--lon", "2", "--date", "2026-01-01"});
  EXPECT_NE(r.err.find("hint"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("nT"), std::string::npos) << r.err;
  // uT data: no hint.
  const Recording ok = uniform_recording(300);
  std::string csv2 = "mx,my,mz\n";
  for (const Vec3& m : ok.m_m_b) csv2 += fmt::format("{},{},{}\n", m.x(), m.y(), m.z());
  TempFile in2(csv2, "rec2.csv");
  const auto r2 = run_cli({"calibrate", "--input", in2.path(), "--lat", "48", "--lon", "2", "--date", "2026-01-01"});
  EXPECT_EQ(r2.err.find("hint"), std::string::npos) << r2.err;
}

// ---- issue 16: the Fusion log's sphere is not ok with a hard-iron sigma under 1 uT ----

TEST(CliCalibrate, FusionSphereIsNotOkWithASmallSigma) {
  const std::string path = shared_file("data/fusion_sensor_data.csv");
  if (path.empty()) GTEST_SKIP() << "../shared/data/fusion_sensor_data.csv is absent";
  const std::string cols =
      std::string(kFusionColumns) + ",ax=Accelerometer X (g),ay=Accelerometer Y (g),az=Accelerometer Z (g)";
  for (const auto& columns : {std::string(kFusionColumns), cols}) {
    const auto r = run_cli({"calibrate", "--input", path, "--columns", columns, "--model", "sphere", "--json"});
    const auto j = nlohmann::json::parse(r.out);
    const bool ok = j["status"] == "ok";
    double sigma = 0.0;
    if (j.contains("hard_iron_sigma"))
      for (const auto& s : j["hard_iron_sigma"]) sigma = std::max(sigma, s.get<double>());
    EXPECT_FALSE(ok && sigma < 1.0) << columns << ": " << r.out;
    if (!ok) {
      EXPECT_EQ(r.code, 3);
    }
  }
}

}  // namespace
}  // namespace maghead::test
