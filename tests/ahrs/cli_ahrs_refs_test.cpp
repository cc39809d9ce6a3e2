// `maghead ahrs`: references through ReferencePolicy (given, calibration scaled by the model's F, model along a
// route, learned), per-row positions, the gyro-unit consistency check, the live pipe. In-process CLI runs on
// logs simulated from known truth (ahrs_sim.hpp), the geomagnetic library as the oracle for the model wiring.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "ahrs_sim.hpp"
#include "maghead/conventions.hpp"
#include "maghead/geomag.hpp"
#include "test_support.hpp"

namespace maghead {
namespace {

using test::run_cli;
using test::TempFile;

using test::num;

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> v;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) v.push_back(l);
  return v;
}

// A route across North America at 50 N, four 8 s legs from 120 W to 60 W (WMM: declination from about +15 deg
// to -15 deg). Each leg is simulated with the model's field at its point (true-north NED, in uT), the body
// turning slowly throughout; the log carries lat_deg, lon_deg, date per row.
struct Leg {
  double lon_deg;
  geomag::FieldPoint p;
};
constexpr double kLat = 50.0, kRate = 100.0, kLeg_s = 8.0;
const char* const kDate = "2026.5";

std::vector<Leg> route() {
  std::vector<Leg> legs;
  for (double lon : {-120.0, -100.0, -80.0, -60.0})
    legs.push_back({lon, geomag::lookup(std::string(geomag::kDefaultModel), kLat, lon, 0.0, kDate, false, "").point});
  return legs;
}

Quat turning_attitude(double t) { return test::quat_from_euler(0.1 * std::sin(0.7 * t), 0.05, 0.2 * t); }

struct RouteLog {
  std::string csv;
  std::vector<Quat> truth;
  std::vector<double> D_deg;  // the model's declination per row
};

RouteLog route_log(const std::vector<Leg>& legs) {
  RouteLog r;
  r.csv = "t_s,gx,gy,gz,ax,ay,az,mx,my,mz,lat_deg,lon_deg,date\n";
  std::size_t k = 0;
  for (std::size_t i = 0; i < legs.size(); ++i) {
    test::SimConfig c;
    c.rate_hz = kRate;
    c.duration_s = kLeg_s;
    c.seed = 7 + i;
    c.F_uT = legs[i].p.F_nT / 1000.0;
    c.dip_rad = deg_to_rad(legs[i].p.I_deg);
    c.declination_rad = deg_to_rad(legs[i].p.D_deg);
    const double t0 = double(i) * kLeg_s;
    const auto d = test::simulate(c, [t0](double t) { return turning_attitude(t0 + t); });
    for (std::size_t j = 0; j < d.samples.size(); ++j, ++k) {
      const auto& s = d.samples[j];
      // The first gyro sample of a leg is zero in the simulation: take the true rate (continuous motion).
      const Vec3 g = (j == 0 && i > 0) ? d.samples[1].gyr_s : s.gyr_s;
      r.csv += num(double(k) / kRate);
      for (const Vec3* v : {&g, &s.acc_s, &s.mag_s})
        for (int a = 0; a < 3; ++a) r.csv += "," + num((*v)[a]);
      r.csv += "," + num(kLat) + "," + num(legs[i].lon_deg) + "," + kDate + "\n";
      r.truth.push_back(d.truth[j]);
      r.D_deg.push_back(legs[i].p.D_deg);
    }
  }
  return r;
}

TEST(CliAhrsRefs, RouteUsesTheModelsDeclinationAndReferencesPerRow) {
  const auto legs = route();
  ASSERT_GT(legs.front().p.D_deg - legs.back().p.D_deg, 20.0);  // the route crosses a declination change
  const RouteLog log = route_log(legs);
  TempFile in(log.csv, "route.csv");
  // The calibration's field_magnitude: the data's unit (uT) at the first point; scaled by F along the route.
  TempFile cal("{\"hard_iron\": [0, 0, 0], \"soft_iron\": [[1,0,0],[0,1,0],[0,0,1]], \"field_magnitude\": " +
                   num(legs[0].p.F_nT / 1000.0) + "}",
               "cal.json");
  // Real time and --smooth (both passes of the smoother take the references valid at each sample).
  for (const char* mode : {"", "--smooth"}) {
    SCOPED_TRACE(mode);
    std::vector<std::string> args = {"ahrs", "--input", in.path(), "--calibration", cal.path()};
    if (*mode) args.emplace_back(mode);
    const auto r = run_cli(args);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto L = lines(r.out);
    ASSERT_EQ(L.size(), log.truth.size() + 1);
    const auto header = test::split_csv_line(L[0]);
    const auto col = [&](const char* name) {
      return std::size_t(std::find(header.begin(), header.end(), name) - header.begin());
    };
    const std::size_t iD = col("declination_deg"), iT = col("true_heading_deg"), iM = col("magnetic_heading_deg"),
                      iq = col("q_w"), iflags = col("flags");
    ASSERT_LT(iflags, header.size());
    EXPECT_EQ(col("lat_deg"), header.size());  // the position columns are inputs, not passed through
    const std::size_t per_leg = std::size_t(kLeg_s * kRate);
    for (std::size_t k = 1; k < L.size(); ++k) {
      const auto f = test::split_csv_line(L[k]);
      // The wiring: the declination column is the model's at the row's point (printed with 6 decimals).
      ASSERT_NEAR(std::stod(f[iD]), log.D_deg[k - 1], 1e-6) << "row " << k;
      EXPECT_NEAR(wrap_difference_deg(std::stod(f[iT]) - std::stod(f[iM])), log.D_deg[k - 1], 2e-6);
      // Norm and dip follow the route: the references never reject the (undisturbed) field.
      EXPECT_EQ(f[iflags].find("mag_rejected"), std::string::npos) << "row " << k << ": " << f[iflags];
      // The attitude against the truth at the end of each leg (after the 3 s initialisation): the 0.2 uT noise on
      // a 13-20 uT horizontal field and the slow turn give well under a degree (cli_ahrs_test bounds 1 deg).
      if (k % per_leg == 0) {
        const Quat q(std::stod(f[iq]), std::stod(f[iq + 1]), std::stod(f[iq + 2]), std::stod(f[iq + 3]));
        EXPECT_LT(rad_to_deg(test::attitude_error_n(q, log.truth[k - 1]).norm()), 1.5) << "row " << k;
      }
    }
  }
  // A fixed declination (the first point's) is off by the declination change at the end: the test tells.
  const auto fixed = run_cli({"ahrs", "--input", in.path(), "--calibration", cal.path(), "--json-summary"});
  ASSERT_EQ(fixed.code, 0) << fixed.err;
  const auto j = nlohmann::json::parse(fixed.out);
  EXPECT_EQ(j["settings"]["declination_source"], "model per row (lat_deg, lon_deg, height_km, date columns)");
  EXPECT_EQ(j["settings"]["references"]["field_norm_source"],
            "calibration field_magnitude, scaled by the model's F along the positions");
  EXPECT_EQ(j["settings"]["references"]["dip_source"], "model");
  EXPECT_EQ(j["settings"]["model_evaluations"], legs.size());  // evaluated only where the position changes
  EXPECT_NEAR(j["settings"]["references"]["field_norm"].get<double>(), legs.back().p.F_nT / 1000.0, 1e-9);
  EXPECT_NEAR(j["settings"]["references"]["dip_deg"].get<double>(), legs.back().p.I_deg, 1e-9);
}

TEST(CliAhrsRefs, FixedPointGivenAndLearnedReferencesAreDescribed) {
  test::SimConfig c;
  c.duration_s = 4.0;
  const auto d = test::simulate(c, turning_attitude);
  std::string csv = "t_s,gx,gy,gz,ax,ay,az,mx,my,mz\n";
  for (std::size_t i = 0; i < d.samples.size(); ++i) {
    const auto& s = d.samples[i];
    csv += num(0.01 * double(i));
    for (const Vec3* v : {&s.gyr_s, &s.acc_s, &s.mag_s})
      for (int a = 0; a < 3; ++a) csv += "," + num((*v)[a]);
    csv += "\n";
  }
  TempFile in(csv, "log.csv");
  const auto p = geomag::lookup(std::string(geomag::kDefaultModel), 45.0, -75.0, 0.0, "2026.0", false, "").point;
  const auto model = run_cli({"ahrs", "--input", in.path(), "--lat", "45", "--lon", "-75", "--date", "2026.0",
                              "--field-norm", "48", "--json-summary"});
  ASSERT_EQ(model.code, 0) << model.err;
  const auto jm = nlohmann::json::parse(model.out);
  EXPECT_EQ(jm["settings"]["declination_source"], "model at --lat/--lon/--date");
  EXPECT_EQ(jm["settings"]["references"]["field_norm_source"], "--field-norm");
  EXPECT_EQ(jm["settings"]["references"]["dip_source"], "model");
  EXPECT_DOUBLE_EQ(jm["settings"]["references"]["field_norm"].get<double>(), 48.0);
  EXPECT_NEAR(jm["settings"]["references"]["dip_deg"].get<double>(), p.I_deg, 1e-9);
  const auto given =
      run_cli({"ahrs", "--input", in.path(), "--declination-deg", "3", "--dip-deg", "63", "--json-summary"});
  ASSERT_EQ(given.code, 0) << given.err;
  const auto jg = nlohmann::json::parse(given.out);
  EXPECT_EQ(jg["settings"]["declination_source"], "--declination-deg");
  EXPECT_EQ(jg["settings"]["references"]["dip_source"], "--dip-deg");
  EXPECT_EQ(jg["settings"]["references"]["field_norm_source"], "running estimate");
  // Learned over the first 2 s: the simulated 48 uT within the 0.2 uT noise.
  EXPECT_NEAR(jg["settings"]["references"]["field_norm"].get<double>(), c.F_uT, 0.1);
  // Bad combinations and values: exit 2, naming the option.
  for (const std::vector<std::string>& bad : {std::vector<std::string>{"--field-norm", "-1"},
                                              {"--dip-deg", "91"},
                                              {"--lat", "45"},
                                              {"--declination-deg", "2", "--lat", "45", "--lon", "0", "--date", "2026"},
                                              {"--model", "WMM2025"},
                                              {"--threads", "3"},
                                              {"--lat", "45", "--lon", "-75", "--date", "1800"}}) {
    std::vector<std::string> args = {"ahrs", "--input", in.path()};
    args.insert(args.end(), bad.begin(), bad.end());
    const auto r = run_cli(args);
    EXPECT_EQ(r.code, 2) << bad[0];
    EXPECT_NE(r.err.find("maghead: error"), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty());
  }
}

TEST(CliAhrsRefs, BadPositionCellsAreReportedAndSkipped) {
  RouteLog log = route_log(route());
  auto L = lines(log.csv);
  L[5] = L[5].substr(0, L[5].rfind(',')) + ",tomorrow";            // line 6: date
  L[9] = L[9].substr(0, L[9].find(",50,")) + ",95,-120," + kDate;  // line 10: lat 95
  std::string csv;
  for (const auto& l : L) csv += l + "\n";
  TempFile in(csv, "route.csv");
  const auto r = run_cli({"ahrs", "--input", in.path()});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("route.csv:6:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("route.csv:10:"), std::string::npos) << r.err;
  EXPECT_EQ(lines(r.out).size(), log.truth.size() + 1 - 2);
  const auto both = run_cli({"ahrs", "--input", in.path(), "--lat", "1", "--lon", "2", "--date", "2026"});
  EXPECT_EQ(both.code, 2);
  EXPECT_NE(both.err.find("drop --lat/--lon/--date"), std::string::npos) << both.err;
  // --smooth along the route: the same bad rows reported and skipped.
  const auto smooth = run_cli({"ahrs", "--input", in.path(), "--smooth"});
  EXPECT_EQ(smooth.code, 2);
  EXPECT_NE(smooth.err.find("route.csv:6:"), std::string::npos) << smooth.err;
  EXPECT_NE(smooth.err.find("route.csv:10:"), std::string::npos) << smooth.err;
  EXPECT_EQ(lines(smooth.out).size(), log.truth.size() + 1 - 2);
}

}  // namespace
}  // namespace maghead
