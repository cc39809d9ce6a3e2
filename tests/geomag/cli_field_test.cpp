// `maghead field`, `maghead field --input`, `maghead grid` and the scenario's model field, in-process.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "maghead/csv.hpp"
#include "maghead/geomag.hpp"
#include "test_support.hpp"

namespace maghead::test {
namespace {

// The WMM2025 report table, first row (2025.0, 0 km, 80 N, 0 E), printed to 0.1 nT and 0.01 deg.
constexpr double kPrinted01Tol_nT = 0.05;
constexpr double kPrinted001Tol_deg = 0.005;

TEST(CliField, JsonPointMatchesTheReportTableAndHasEveryKey) {
  const auto r = run_cli({"field", "--lat", "80", "--lon", "0", "--height-km", "0", "--date", "2025.0", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"model",
                        "date_decimal_year",
                        "lat_deg",
                        "lon_deg",
                        "height_km",
                        "X_nT",
                        "Y_nT",
                        "Z_nT",
                        "H_nT",
                        "F_nT",
                        "I_deg",
                        "D_deg",
                        "GV_deg",
                        "Xdot_nT_per_yr",
                        "Ydot_nT_per_yr",
                        "Zdot_nT_per_yr",
                        "Hdot_nT_per_yr",
                        "Fdot_nT_per_yr",
                        "Idot_deg_per_yr",
                        "Ddot_deg_per_yr",
                        "uncertainty",
                        "zone"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["model"], "wmm2025");
  EXPECT_NEAR(j["X_nT"].get<double>(), 6521.6, kPrinted01Tol_nT);
  EXPECT_NEAR(j["Z_nT"].get<double>(), 54791.5, kPrinted01Tol_nT);
  EXPECT_NEAR(j["GV_deg"].get<double>(), 1.28, kPrinted001Tol_deg);
  EXPECT_NEAR(j["Ydot_nT_per_yr"].get<double>(), 59.5, kPrinted01Tol_nT);
  EXPECT_EQ(j["zone"], "ok");
  // The published WMM2025 error model: X 137 nT, ..., D sigma = sqrt(0.26^2 + (5417 / H)^2) deg.
  const auto& u = j["uncertainty"];
  EXPECT_EQ(u["X_nT"].get<double>(), 137.0);
  EXPECT_EQ(u["I_deg"].get<double>(), 0.20);
  const double H = j["H_nT"].get<double>();
  EXPECT_NEAR(u["D_deg"].get<double>(), std::hypot(0.26, 5417.0 / H), 1e-12);
}

TEST(CliField, EquatorHasNoGridVariationAndIgrfNoUncertainty) {
  const auto r = run_cli({"field", "--lat", "0", "--lon", "120", "--date", "2025.0", "--model", "igrf14", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["GV_deg"].is_null());
  EXPECT_TRUE(j["uncertainty"].is_null());
  EXPECT_EQ(j["model"], "igrf14");
}

TEST(CliField, TableNamesEveryElementWithItsUnit) {
  const auto r = run_cli({"field", "--lat", "45", "--lon", "-75", "--date", "2026-03-01"});
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* s : {"X  north component", "nT/yr", "D  declination (+ east)", "I  inclination", "deg/yr",
                        "GV grid variation", "zone", "1-sigma"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s << "\n" << r.out;
}

TEST(CliField, BlackoutZoneWarnsOnStderr) {
  // 100-point table row 1: H = 1504 nT at 89 N, 121 W, 28 km.
  const auto r = run_cli({"field", "--lat", "89", "--lon", "-121", "--height-km", "28", "--date", "2025", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["zone"], "blackout");
  EXPECT_NE(r.err.find("warning"), std::string::npos);
  EXPECT_NE(r.err.find("blackout"), std::string::npos);
}

TEST(CliField, IsoDateIsDayOfYearOverDaysInYear) {
  const auto r = run_cli({"field", "--lat", "10", "--lon", "10", "--date", "2028-03-01", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  // 2028 is a leap year: 1 March is day 31 + 29 + 1 = 61.
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(r.out)["date_decimal_year"].get<double>(), 2028.0 + 60.0 / 366.0);
}

TEST(CliField, InvalidQueriesExitTwoWithTheRange) {
  struct Case {
    std::vector<std::string> args;
    const char* fragment;
  } cases[] = {
      {{"field", "--lat", "10", "--lon", "10", "--date", "2031"}, "2025.0 to 2030.0"},
      {{"field", "--lat", "91", "--lon", "10", "--date", "2026"}, "latitude 91 deg outside [-90, 90]"},
      {{"field", "--lat", "10", "--lon", "10", "--date", "2026", "--height-km", "1200"}, "outside [-10, 1000] km"},
      {{"field", "--lat", "10", "--lon", "10", "--date", "2026-02-30"}, "month 2 has 28 days"},
      {{"field", "--lat", "10", "--lon", "10", "--date", "soon"}, "neither a decimal year"},
      {{"field", "--lat", "10", "--lon", "10", "--date", "2026", "--model", "wmm1990"}, "not a built-in model"},
      {{"field", "--lat", "10", "--lon", "nan", "--date", "2026"}, "not finite"},
  };
  for (const auto& c : cases) {
    const auto r = run_cli(c.args);
    EXPECT_EQ(r.code, 2) << c.fragment;
    EXPECT_NE(r.err.find(c.fragment), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty());
  }
  const auto r = run_cli({"field", "--lat", "10", "--lon", "10", "--date", "2031", "--extrapolate"});
  EXPECT_EQ(r.code, 0) << r.err;
}

std::vector<std::map<std::string, std::string>> parse_csv(const std::string& text) {
  std::istringstream in(text);
  CsvReader csv(in, "output");
  std::vector<std::map<std::string, std::string>> rows;
  while (csv.next()) {
    std::map<std::string, std::string> row;
    for (std::size_t i = 0; i < csv.size(); ++i) row[csv.header()[i]] = std::string(csv.field(i));
    rows.push_back(row);
  }
  return rows;
}

double num(const std::map<std::string, std::string>& row, const std::string& key) {
  double v = 0;
  EXPECT_EQ(parse_number(row.at(key), v), NumberStatus::ok) << key << "=" << row.at(key);
  return v;
}

const char* kElementKeys[] = {"X_nT",
                              "Y_nT",
                              "Z_nT",
                              "H_nT",
                              "F_nT",
                              "I_deg",
                              "D_deg",
                              "Xdot_nT_per_yr",
                              "Ydot_nT_per_yr",
                              "Zdot_nT_per_yr",
                              "Hdot_nT_per_yr",
                              "Fdot_nT_per_yr",
                              "Idot_deg_per_yr",
                              "Ddot_deg_per_yr"};

// The issue's requirement: point, batch and grid paths agree to 1e-9 nT (and deg).
constexpr double kPathsAgreeTol = 1e-9;

TEST(CliFieldBatch, KeepsGoodRowsReportsBadOnesAndAgreesWithThePointPath) {
  const TempFile in(
      "id,height_km,date,lat_deg,lon_deg\n"
      "a,0,2025.5,45,-75\n"
      "b,0,2025.5,95,-75\n"
      "\"c,1\",10,2027-06-30,-60,130\n"
      "d,0,2035,0,0\n",
      "points.csv");
  const auto r = run_cli({"field", "--input", in.path()});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(in.path() + ":3: latitude 95"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(in.path() + ":5: date 2035"), std::string::npos) << r.err;
  // One output row per input row (issue 15/14: alignment): the bad rows b and d have empty results.
  const auto all_rows = parse_csv(r.out);
  ASSERT_EQ(all_rows.size(), 4u);
  EXPECT_EQ(all_rows[1].at("id"), "b");
  EXPECT_EQ(all_rows[3].at("id"), "d");
  for (const char* k : kElementKeys) {
    EXPECT_TRUE(all_rows[1].at(k).empty()) << k;
    EXPECT_TRUE(all_rows[3].at(k).empty()) << k;
  }
  const std::vector<std::map<std::string, std::string>> rows = {all_rows[0], all_rows[2]};
  EXPECT_EQ(rows[0].at("id"), "a");
  EXPECT_EQ(rows[1].at("id"), "c,1");
  EXPECT_TRUE(rows[0].at("GV_deg").empty());
  EXPECT_FALSE(rows[1].at("GV_deg").empty());
  const auto model = geomag::resolve_model("wmm2025");
  for (const auto& row : rows) {
    const double year = geomag::parse_date(row.at("date"), "test");
    const auto p = run_cli({"field", "--lat", row.at("lat_deg"), "--lon", row.at("lon_deg"), "--height-km",
                            row.at("height_km"), "--date", row.at("date"), "--json"});
    const auto j = nlohmann::json::parse(p.out);
    EXPECT_EQ(j["date_decimal_year"].get<double>(), year);
    for (const char* k : kElementKeys) EXPECT_NEAR(num(row, k), j[k].get<double>(), kPathsAgreeTol) << k;
  }
}

// An earlier output read again (a re-run, or a file that already carries some result columns): the input's result
// columns are kept as input_<name>, so that the header stays unique and each result has one column (found by
// fuzz_logs: a column named Y_nT in the input gave a header with Y_nT twice).
TEST(CliFieldBatch, AnInputThatCarriesResultColumnsKeepsThemRenamed) {
  const TempFile in("date,lat_deg,lon_deg,height_km\n2025.5,45,-75,0\n2027-06-30,-60,130,10\n", "points.csv");
  const auto first = run_cli({"field", "--input", in.path()});
  ASSERT_EQ(first.code, 0) << first.err;
  const TempFile again(first.out, "again.csv");
  const auto second = run_cli({"field", "--input", again.path()});
  ASSERT_EQ(second.code, 0) << second.err;
  const std::string header = second.out.substr(0, second.out.find('\n'));
  std::set<std::string> names;
  std::istringstream fields(header);
  for (std::string name; std::getline(fields, name, ',');)
    EXPECT_TRUE(names.insert(name).second) << "duplicated column " << name;
  const auto rows0 = parse_csv(first.out), rows1 = parse_csv(second.out);
  ASSERT_EQ(rows1.size(), rows0.size());
  for (std::size_t r = 0; r < rows0.size(); ++r) {
    EXPECT_EQ(rows1[r].at("input_zone"), rows0[r].at("zone"));
    for (const char* k : kElementKeys) {
      EXPECT_EQ(rows1[r].at(std::string("input_") + k), rows0[r].at(k)) << k;  // passed through as text
      EXPECT_NEAR(num(rows1[r], k), num(rows0[r], k), kPathsAgreeTol) << k;    // and computed again
    }
  }
}

TEST(CliGrid, AgreesWithThePointPathOnEveryNode) {
  const auto r = run_cli({"grid", "--lat-range", "-90:90:45", "--lon-range", "-180:180:60", "--date", "2026.25",
                          "--height-km", "5", "--model", "wmmhr2025"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto rows = parse_csv(r.out);
  ASSERT_EQ(rows.size(), 5u * 7u);
  for (const auto& row : rows) {
    const auto p = run_cli({"field", "--lat", row.at("lat_deg"), "--lon", row.at("lon_deg"), "--height-km", "5",
                            "--date", "2026.25", "--model", "wmmhr2025", "--json"});
    const auto j = nlohmann::json::parse(p.out);
    for (const char* k : kElementKeys) EXPECT_NEAR(num(row, k), j[k].get<double>(), kPathsAgreeTol) << k;
  }
}

TEST(CliGrid, OneElementAndBadRanges) {
  const auto r = run_cli({"grid", "--lat-range", "0:10:5", "--lon-range", "0:1:1", "--date", "2026", "--element", "D"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.substr(0, r.out.find('\n')), "lat_deg,lon_deg,D_deg");
  EXPECT_EQ(parse_csv(r.out).size(), 6u);
  EXPECT_EQ(run_cli({"grid", "--lat-range", "0:10", "--lon-range", "0:1:1", "--date", "2026"}).code, 2);
  EXPECT_EQ(run_cli({"grid", "--lat-range", "0:100:10", "--lon-range", "0:1:1", "--date", "2026"}).code, 2);
  EXPECT_EQ(run_cli({"grid", "--lat-range", "0:1:1", "--lon-range", "0:1:1", "--element", "Q"}).code, 2);
}

// Issue 3 item 7: the scenario's Earth field from the model. Error-free scenario: the NED field equals the
// model's X, Y, Z (report table row 1, printed to 0.1 nT = 1e-4 uT).
TEST(ScenarioModelField, EarthFieldComesFromTheModel) {
  const TempFile f(R"({"attitude_deg": {"roll": 0, "pitch": 0, "yaw": 30},
    "earth_field": {"model": "wmm2025", "lat_deg": 80, "lon_deg": 0, "height_km": 0, "date": "2025.0"}})",
                   "s.json");
  const auto r = run_cli({"scenario", f.path(), "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  constexpr double kTol_uT = 0.05e-3;
  EXPECT_NEAR(j["earth_field_ned_uT"][0].get<double>(), 6.5216, kTol_uT);
  EXPECT_NEAR(j["earth_field_ned_uT"][1].get<double>(), 0.1459, kTol_uT);
  EXPECT_NEAR(j["earth_field_ned_uT"][2].get<double>(), 54.7915, kTol_uT);

  const TempFile late(R"({"attitude_deg": {"yaw": 30},
    "earth_field": {"model": "wmm2025", "lat_deg": 80, "lon_deg": 0, "date": "2040-01-01"}})",
                      "late.json");
  const auto bad = run_cli({"scenario", late.path()});
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("2025.0 to 2030.0"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace maghead::test
