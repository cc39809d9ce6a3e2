// `maghead calibrate` through the CLI library, in-process: simulated CSV files, bad input, refusal, the Fusion log.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fmt/format.h>

#include <string>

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
  EXPECT_LT((cal.hard_iron_b - kHardIron).cwiseAbs().maxCoeff(), kHardIronTol_uT);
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
  const auto r =
      run_cli({"calibrate", "--input", in.path(), "--lat", "52.5", "--lon", "13.3", "--date", "2026-03-01", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_DOUBLE_EQ(j["field_magnitude"].get<double>(), fp.F_nT / 1000.0);
  // The heading error uses the model's horizontal field H.
  EXPECT_NEAR(j["heading_error_deg"].get<double>(),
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
  const auto r = run_cli({"calibrate", "--input", in.path(), "--json", "--output", out_path});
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
  const auto r = run_cli({"calibrate", "--input", path, "--columns", kFusionColumns, "--model", "sphere", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_LT(j["residual_rms"].get<double>(), 0.5 * j["raw_residual_rms"].get<double>());
  EXPECT_NEAR(j["field_magnitude"].get<double>(), 40.0, 3.0);
  EXPECT_EQ(j["repeated_rows_removed"].get<int>(), 13514 - 2669);  // 2669 magnetometer updates in 13514 rows
}

}  // namespace
}  // namespace maghead::test
