// `maghead budget` through the CLI library, in-process: JSON keys, the table, sweeps and bad input.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "maghead/budget.hpp"
#include "test_support.hpp"

namespace maghead::test {
namespace {

// The Example 6.1 inputs (the seed's INPUTS block) in the scenario schema; `sigma` is added per test.
std::string example_with(const std::string& extra) {
  return R"({"attitude_deg": {"roll": 4, "pitch": -6, "yaw": 30},
 "attitude_error_deg": {"roll": 0.1, "pitch": -0.15},
 "earth_field": {"magnitude_uT": 45, "declination_deg": 10, "dip_deg": 40},
 "declination_error_deg": 0.3,
 "anomaly_ned_uT": [2, -1.8, 3],
 "hard_iron_body_uT": [-1, -0.5, 1],
 "soft_iron_body": [[0.012, -0.014, 0.006], [-0.008, 0.007, 0.017], [0.003, -0.019, -0.011]])" +
         extra + "}";
}
const char* kSigma = R"(, "sigma": {"roll_deg": 0.1, "pitch_deg": 0.1, "declination_deg": 0.3, "anomaly_uT": 1.0,
 "hard_iron_uT": 0.5, "soft_iron": 0.01, "noise_uT": 0.1})";

std::set<std::string> keys_of(const nlohmann::json& j) {
  std::set<std::string> k;
  for (auto it = j.begin(); it != j.end(); ++it) k.insert(it.key());
  return k;
}

TEST(CliBudget, JsonHasTheKeysOfTheIssue) {
  TempFile f(example_with(kSigma), "b.json");
  const auto r = run_cli({"budget", f.path(), "--json", "--monte-carlo", "2000", "--seed", "5"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(keys_of(j), (std::set<std::string>{"total_heading_error_deg", "contributions_deg", "interaction_deg",
                                               "sensitivities", "monte_carlo"}));
  EXPECT_NEAR(j["total_heading_error_deg"].get<double>(), 4.644700992, 0.5e-9);
  EXPECT_EQ(keys_of(j["contributions_deg"]), (std::set<std::string>{"roll_error", "pitch_error", "declination_error",
                                                                    "anomaly", "hard_iron", "soft_iron"}));
  EXPECT_EQ(j["sensitivities"].size(), kErrorParameterCount);
  EXPECT_EQ(j["sensitivities"]["declination_error_deg_per_deg"].get<double>(), 1.0);
  const auto& mc = j["monte_carlo"];
  EXPECT_EQ(keys_of(mc), (std::set<std::string>{"n", "mean_deg", "std_deg", "rms_deg", "p95_abs_deg",
                                                "linearised_std_deg", "per_source"}));
  EXPECT_EQ(mc["n"].get<int>(), 2000);
  EXPECT_EQ(mc["per_source"].size(), kErrorSourceCount);
  EXPECT_TRUE(mc["per_source"].contains("noise"));
  EXPECT_EQ(keys_of(mc["per_source"]["anomaly"]),
            (std::set<std::string>{"mean_deg", "std_deg", "rms_deg", "p95_abs_deg", "linearised_std_deg"}));
  double sum = j["interaction_deg"].get<double>();
  for (const auto& c : j["contributions_deg"]) sum += c.get<double>();
  EXPECT_NEAR(sum, 4.644700992, 0.5e-9);
}

TEST(CliBudget, NoMonteCarloKeyWithoutTheOption) {
  TempFile f(example_with(""), "b.json");
  const auto r = run_cli({"budget", f.path(), "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(nlohmann::json::parse(r.out).contains("monte_carlo"));
}

TEST(CliBudget, SameSeedSameOutput) {
  TempFile f(example_with(kSigma), "b.json");
  const auto a = run_cli({"budget", f.path(), "--json", "--monte-carlo", "5000", "--seed", "11"});
  const auto b = run_cli({"budget", f.path(), "--json", "--monte-carlo", "5000", "--seed", "11"});
  ASSERT_EQ(a.code, 0) << a.err;
  EXPECT_EQ(a.out, b.out);
}

TEST(CliBudget, TableIsSortedBySizeWithBars) {
  TempFile f(example_with(""), "b.json");
  const auto r = run_cli({"budget", f.path()});
  ASSERT_EQ(r.code, 0) << r.err;
  // Example 6.1 alone-contributions (deg): anomaly 3.36, hard iron 1.55, soft iron -0.54, declination 0.3,
  // roll 0.068, pitch 0.043 (from the breakdown test's re-derivation).
  const char* in_order[] = {"anomaly",    "hard_iron",   "soft_iron",  "declination_error",
                            "roll_error", "pitch_error", "interaction"};
  std::size_t pos = r.out.find("CONTRIBUTIONS");
  ASSERT_NE(pos, std::string::npos) << r.out;
  for (const char* s : in_order) {
    const auto p = r.out.find(std::string("  ") + s + " ", pos);
    ASSERT_NE(p, std::string::npos) << "missing or out of order: " << s << "\n" << r.out;
    pos = p;
  }
  EXPECT_NE(r.out.find("4.644700992"), std::string::npos);
  EXPECT_NE(r.out.find("########################################"), std::string::npos);  // the largest, full bar
  EXPECT_NE(r.out.find("deg/uT"), std::string::npos);
}

TEST(CliBudget, YawSweepPrintsTheDeviationCoefficients) {
  TempFile f(example_with(kSigma), "b.json");
  const auto r = run_cli({"budget", f.path(), "--json", "--sweep", "yaw"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto sw = nlohmann::json::parse(r.out)["sweep"];
  EXPECT_EQ(sw["variable"], "yaw");
  ASSERT_EQ(sw["points"].size(), 72u);
  EXPECT_NEAR(sw["points"][6]["yaw_deg"].get<double>(), 30.0, 1e-12);
  EXPECT_NEAR(sw["points"][6]["heading_error_deg"].get<double>(), 4.644700992, 0.5e-9);  // the scenario's own yaw
  EXPECT_GT(sw["points"][6]["sigma_deg"].get<double>(), 0.0);
  EXPECT_EQ(keys_of(sw["deviation_curve"]),
            (std::set<std::string>{"A_deg", "B_deg", "C_deg", "D_deg", "E_deg", "rms_residual_deg"}));
  const auto t = run_cli({"budget", f.path(), "--sweep", "yaw"});
  EXPECT_NE(t.out.find("DEVIATION CURVE"), std::string::npos);
  EXPECT_NE(t.out.find("A = "), std::string::npos);
}

// Exit 2 with the reason on stderr.
void expect_bad(const std::vector<std::string>& args, const std::string& reason) {
  const auto r = run_cli(args);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.err.find(reason), std::string::npos) << r.err;
}

TEST(CliBudget, BadInputExitsTwoWithTheReason) {
  TempFile neg(example_with(R"(, "sigma": {"anomaly_uT": -1})"), "neg.json");
  expect_bad({"budget", neg.path()}, "sigma.anomaly_uT': a standard deviation must not be negative");
  TempFile unknown(example_with(R"(, "sigma": {"anomaly": 1})"), "unk.json");
  expect_bad({"budget", unknown.path()}, "sigma.anomaly': unknown key");
  TempFile top(example_with(R"(, "sigmas": {})"), "top.json");
  expect_bad({"budget", top.path()}, "sigmas': unknown key");
  TempFile word(example_with(R"(, "sigma": {"declination_deg": "database"})"), "word.json");
  expect_bad({"budget", word.path()}, "expected a number or \"model\"");
  TempFile no_model(example_with(R"(, "sigma": {"declination_deg": "model"})"), "nomodel.json");
  expect_bad({"budget", no_model.path()}, "needs an earth_field taken from a geomagnetic model");

  TempFile ok(example_with(kSigma), "ok.json");
  expect_bad({"budget", ok.path(), "--monte-carlo", "0"}, "N must be at least 1, got 0");
  expect_bad({"budget", ok.path(), "--monte-carlo", "-3"}, "N must be at least 1, got -3");
  expect_bad({"budget", ok.path(), "--monte-carlo", "many"}, "usage error");
  expect_bad({"budget", ok.path(), "--seed", "4"}, "usage error");  // --seed needs --monte-carlo
  expect_bad({"budget", ok.path(), "--sweep", "roll"}, "expected yaw, dip or latitude");
  expect_bad({"budget", ok.path(), "--sweep", "latitude"}, "needs an earth_field taken from a geomagnetic model");
  TempFile plain(example_with(""), "plain.json");
  expect_bad({"budget", plain.path(), "--monte-carlo", "10"}, "needs a 'sigma' block");
  expect_bad({"budget", "/nonexistent/budget.json"}, "cannot open file");
}

// Issue 15 item 4: sigmas near 1e155 overflowed the propagation (inf, then "internal error", or -nan with
// --monte-carlo). They are beyond any meaningful budget: a clear error, exit 2, for every key.
TEST(CliBudget, HugeSigmaIsAnErrorNotInf) {
  for (const char* key :
       {"roll_deg", "pitch_deg", "declination_deg", "anomaly_uT", "hard_iron_uT", "soft_iron", "noise_uT"}) {
    TempFile f(example_with(std::string(R"(, "sigma": {")") + key + R"(": 1e155})"), "b.json");
    for (const std::vector<std::string>& extra :
         {std::vector<std::string>{}, std::vector<std::string>{"--monte-carlo", "10"}}) {
      std::vector<std::string> args = {"budget", f.path()};
      args.insert(args.end(), extra.begin(), extra.end());
      const auto r = run_cli(args);
      EXPECT_EQ(r.code, 2) << key << ": " << r.err;
      EXPECT_NE(r.err.find(std::string("key 'sigma.") + key + "'"), std::string::npos) << r.err;
      EXPECT_EQ(r.out.find("inf"), std::string::npos) << r.out;
      EXPECT_EQ(r.out.find("nan"), std::string::npos) << r.out;
    }
  }
}

// Issue 14 item 10: one Monte Carlo trial has no standard deviation: null in JSON, "-" in the table, not 0.
TEST(CliBudget, OneTrialHasNoStandardDeviation) {
  TempFile f(example_with(kSigma), "b.json");
  const auto r = run_cli({"budget", f.path(), "--json", "--monte-carlo", "1"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["monte_carlo"]["std_deg"].is_null()) << j["monte_carlo"];
  for (const auto& [name, st] : j["monte_carlo"]["per_source"].items()) EXPECT_TRUE(st["std_deg"].is_null()) << name;
  const auto table = run_cli({"budget", f.path(), "--monte-carlo", "1"});
  ASSERT_EQ(table.code, 0) << table.err;
  EXPECT_EQ(table.out.find("nan"), std::string::npos) << table.out;
  const auto at = table.out.find("  all sources  ");
  ASSERT_NE(at, std::string::npos) << table.out;
  const std::string row = table.out.substr(at, table.out.find('\n', at) - at);
  EXPECT_NE(row.find(" -"), std::string::npos) << row;
}

TEST(CliBudget, UndefinedHeadingExitsThree) {
  const auto r = run_cli({"budget", TempFile(R"({"attitude_deg": {}, "earth_field": {"magnitude_uT": 45,
      "declination_deg": 0, "dip_deg": 90}})",
                                             "v.json")
                                        .path()});
  EXPECT_EQ(r.code, 3);
}

// The WMM2025 error model (WMM2025 technical report, uncertainty table): sigma_D = sqrt(0.26^2 + (5417 / H)^2) deg
// with H in nT.
TEST(CliBudget, ModelDeclinationSigmaIsTheWmmUncertainty) {
  const std::string model_scenario = R"({"attitude_deg": {"roll": 2, "pitch": 3, "yaw": 120},
 "earth_field": {"model": "wmm2025", "lat_deg": 52.0, "lon_deg": -1.5, "height_km": 0.1, "date": "2026-06-01"},
 "sigma": {"declination_deg": "model"}})";
  TempFile f(model_scenario, "m.json");
  const BudgetInput in = load_budget_file(f.path());
  ASSERT_TRUE(in.sigma.has_value());
  EXPECT_TRUE(in.sigma->declination_from_model);
  const double H_nT = 1000.0 * in.scenario.field_magnitude_uT * std::cos(in.scenario.dip_rad);
  const double expected_deg = std::sqrt(0.26 * 0.26 + std::pow(5417.0 / H_nT, 2));
  EXPECT_NEAR(in.sigma->declination_rad * 180.0 / 3.14159265358979323846, expected_deg, 1e-12);

  const auto r = run_cli({"budget", f.path(), "--json", "--monte-carlo", "1000", "--sweep", "latitude"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["monte_carlo"]["per_source"]["declination_error"]["linearised_std_deg"].get<double>(), expected_deg,
              1e-12);
  const auto& pts = j["sweep"]["points"];
  ASSERT_EQ(pts.size(), 35u);
  for (const auto& p : pts) {
    if (!p["defined"].get<bool>()) continue;
    EXPECT_GE(p["sigma_deg"].get<double>(), 0.26 - 1e-12);  // the constant part of the error model
  }
}

}  // namespace
}  // namespace maghead::test
