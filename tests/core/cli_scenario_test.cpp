// `maghead example` and `maghead scenario` through the CLI library, in-process.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>

#include "test_support.hpp"

namespace maghead::test {
namespace {

// The Example 6.1 inputs in the scenario schema (from the seed's INPUTS block).
const char* kExampleScenario = R"({"attitude_deg": {"roll": 4, "pitch": -6, "yaw": 30},
 "attitude_error_deg": {"roll": 0.1, "pitch": -0.15},
 "earth_field": {"magnitude_uT": 45, "declination_deg": 10, "dip_deg": 40},
 "declination_error_deg": 0.3,
 "anomaly_ned_uT": [2, -1.8, 3],
 "hard_iron_body_uT": [-1, -0.5, 1],
 "soft_iron_body": [[0.012, -0.014, 0.006], [-0.008, 0.007, 0.017], [0.003, -0.019, -0.011]]})";

const char* kKeys[] = {"dcm_nav_to_body",      "earth_field_ned_uT",   "total_field_ned_uT",   "total_field_body_uT",
                       "soft_iron_factor",     "magnetometer_body_uT", "roll_measured_rad",    "pitch_measured_rad",
                       "heading_y_uT",         "heading_x_uT",         "magnetic_heading_deg", "magnetic_heading_rad",
                       "declination_used_deg", "true_heading_deg",     "true_heading_rad",     "heading_error_deg",
                       "heading_error_rad"};

TEST(CliExample, JsonHasEveryKeyAndTheSeedNumbers) {
  const auto r = run_cli({"example", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* k : kKeys) EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_NEAR(j["magnetic_heading_deg"].get<double>(), 24.34470099, 0.5e-8);
  EXPECT_NEAR(j["true_heading_deg"].get<double>(), 34.64470099, 0.5e-8);
  EXPECT_NEAR(j["heading_error_deg"].get<double>(), 4.644700992, 0.5e-9);
  EXPECT_NEAR(j["dcm_nav_to_body"][1][0].get<double>(), -0.505096681, 0.5e-9);
  EXPECT_NEAR(j["magnetometer_body_uT"][2].get<double>(), 30.23195228, 0.5e-8);
}

TEST(CliExample, TableShowsTheSeedDigitsInOrder) {
  const auto r = run_cli({"example"});
  ASSERT_EQ(r.code, 0) << r.err;
  const char* in_order[] = {"0.861281226", "33.94829280", "35.94829280",  "36.38024145", "1.012000000",
                            "36.16484265", "0.071558499", "-0.107337749", "14.85128",    "32.82364",
                            "24.344700",   "0.424895188", "10.300000000", "34.644700",   "4.644700992"};
  std::size_t pos = 0;
  for (const char* s : in_order) {
    const auto p = r.out.find(s, pos);
    ASSERT_NE(p, std::string::npos) << "missing or out of order: " << s << "\n" << r.out;
    pos = p;
  }
}

TEST(CliScenario, ExampleInputsFromFileMatchExample) {
  TempFile f(kExampleScenario, "s.json");
  const auto a = run_cli({"scenario", f.path(), "--json"});
  const auto b = run_cli({"example", "--json"});
  ASSERT_EQ(a.code, 0) << a.err;
  EXPECT_EQ(nlohmann::json::parse(a.out), nlohmann::json::parse(b.out));
}

TEST(CliScenario, DefaultsAreZero) {
  TempFile f(R"({"attitude_deg": {"roll": 0, "pitch": 0, "yaw": 123},
                 "earth_field": {"magnitude_uT": 50, "declination_deg": 0, "dip_deg": 60}})",
             "s.json");
  const auto r = run_cli({"scenario", f.path(), "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["true_heading_deg"].get<double>(), 123.0, 1e-10);
  EXPECT_NEAR(j["heading_error_deg"].get<double>(), 0.0, 1e-10);
}

struct BadCase {
  const char* name;
  const char* json;
  const char* expect;  // substring of the message
};

TEST(CliScenario, BadInputExitsTwoNamingFileAndKey) {
  const BadCase cases[] = {
      {"invalid", "{\"attitude_deg\": ", "invalid JSON"},
      {"missing attitude", R"({"earth_field": {"magnitude_uT": 45, "declination_deg": 10, "dip_deg": 40}})",
       "key 'attitude_deg': required key is missing"},
      {"missing field key", R"({"attitude_deg": {"yaw": 1}, "earth_field": {"magnitude_uT": 45, "dip_deg": 40}})",
       "key 'earth_field.declination_deg'"},
      {"wrong type",
       R"({"attitude_deg": {"yaw": "30"}, "earth_field": {"magnitude_uT": 45, "declination_deg": 10, "dip_deg": 40}})",
       "key 'attitude_deg.yaw': expected a number"},
      {"2x3 matrix",
       R"({"attitude_deg": {"yaw": 1}, "earth_field": {"magnitude_uT": 45, "declination_deg": 10, "dip_deg": 40},
        "soft_iron_body": [[0,0,0],[0,0,0]]})",
       "key 'soft_iron_body': expected a 3x3 matrix"},
      {"non-finite",
       R"({"attitude_deg": {"yaw": 1e400}, "earth_field": {"magnitude_uT": 45, "declination_deg": 10, "dip_deg": 40}})",
       "number overflow"},
      {"unknown key",
       R"({"attitude_deg": {"yaw": 1}, "earth_field": {"magnitude_uT": 45, "declination_deg": 10, "dip_deg": 40},
        "hard_iron_uT": [1,2,3]})",
       "key 'hard_iron_uT': unknown key"},
      {"unknown nested",
       R"({"attitude_deg": {"yaw": 1, "rol": 2}, "earth_field": {"magnitude_uT": 45, "declination_deg": 10, "dip_deg": 40}})",
       "key 'attitude_deg.rol': unknown key"},
      {"dip range",
       R"({"attitude_deg": {"yaw": 1}, "earth_field": {"magnitude_uT": 45, "declination_deg": 10, "dip_deg": 95}})",
       "key 'earth_field.dip_deg'"},
      {"not an object", "[1, 2]", "expected a JSON object"},
  };
  for (const auto& c : cases) {
    TempFile f(c.json, "bad.json");
    const auto r = run_cli({"scenario", f.path(), "--json"});
    EXPECT_EQ(r.code, 2) << c.name;
    EXPECT_TRUE(r.out.empty()) << c.name;
    EXPECT_NE(r.err.find(f.path()), std::string::npos) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.name << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << c.name << ": one line";
  }
  const auto missing = run_cli({"scenario", "/nonexistent/x.json"});
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("/nonexistent/x.json"), std::string::npos);
}

TEST(CliScenario, UndefinedHeadingExitsThree) {
  // Field straight down and level sensor: no horizontal component.
  TempFile vertical(
      R"({"attitude_deg": {"yaw": 10}, "earth_field": {"magnitude_uT": 50, "declination_deg": 0, "dip_deg": 90}})",
      "v.json");
  const auto r = run_cli({"scenario", vertical.path(), "--json"});
  EXPECT_EQ(r.code, 3);
  EXPECT_TRUE(r.out.empty());
  EXPECT_NE(r.err.find("horizontal field"), std::string::npos) << r.err;
  TempFile nose_up(
      R"({"attitude_deg": {"pitch": 90}, "earth_field": {"magnitude_uT": 50, "declination_deg": 0, "dip_deg": 60}})",
      "p.json");
  const auto p = run_cli({"scenario", nose_up.path()});
  EXPECT_EQ(p.code, 3);
  EXPECT_NE(p.err.find("pitch"), std::string::npos) << p.err;
}

TEST(Cli, UsageHelpVersion) {
  EXPECT_EQ(run_cli({}).code, 2);
  EXPECT_EQ(run_cli({"frobnicate"}).code, 2);
  EXPECT_EQ(run_cli({"example", "--bogus"}).code, 2);
  EXPECT_EQ(run_cli({"scenario"}).code, 2);
  const auto h = run_cli({"--help"});
  EXPECT_EQ(h.code, 0);
  EXPECT_NE(h.out.find("example"), std::string::npos);
  const auto sh = run_cli({"scenario", "--help"});
  EXPECT_EQ(sh.code, 0);
  EXPECT_NE(sh.out.find("--json"), std::string::npos) << sh.out;
  const auto v = run_cli({"--version"});
  EXPECT_EQ(v.code, 0);
  EXPECT_NE(v.out.find("maghead "), std::string::npos);
  const auto u = run_cli({"frobnicate"});
  EXPECT_EQ(std::count(u.err.begin(), u.err.end(), '\n'), 1) << u.err;
}

}  // namespace
}  // namespace maghead::test
