// Dates, model names and coefficient files at the edges (issue 14 items 4, 6, 10; issue 15 item 4): ISO 8601
// date-times, the supported date range, advice naming the built-in model that covers a date, case-insensitive
// model names, and coefficient magnitudes no real model has.
#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <vector>

#include "maghead/csv.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "maghead/geomag/model.hpp"
#include "maghead/geomag/readers.hpp"
#include "test_support.hpp"

namespace maghead::test {
namespace {

using geomag::parse_date;

std::string date_error(const std::string& text) {
  try {
    parse_date(text, "--date");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// Decimal years by hand: year + (day_of_year - 1 + hours / 24) / days_in_year (NOAA, with the time of day).
// 21 June 2026 is day 31 + 28 + 31 + 30 + 31 + 21 = 172 of 365. The arithmetic of the parser and of these
// expressions round the same few operations differently: 1e-12 yr (30 us) covers it.
constexpr double kYearTol = 1e-12;

TEST(Dates, IsoDateTimesCountTheTimeOfDayInUtc) {
  const double june21_10h = 2026.0 + (171.0 + 10.0 / 24.0) / 365.0;
  EXPECT_NEAR(parse_date("2026-06-21T10:00:00Z", "x"), june21_10h, kYearTol);
  EXPECT_NEAR(parse_date("2026-06-21T10:00Z", "x"), june21_10h, kYearTol);
  EXPECT_NEAR(parse_date("2026-06-21T10:00:00", "x"), june21_10h, kYearTol);  // no zone: UTC
  EXPECT_NEAR(parse_date("2026-06-21 10:00:00z", "x"), june21_10h, kYearTol);
  EXPECT_NEAR(parse_date("2026-06-21T12:00:00+02:00", "x"), june21_10h, kYearTol);
  EXPECT_NEAR(parse_date("2026-06-21T12:00:00+0200", "x"), june21_10h, kYearTol);
  EXPECT_NEAR(parse_date("2026-06-21T12:00+02", "x"), june21_10h, kYearTol);
  EXPECT_NEAR(parse_date("2026-06-21T05:30:00-04:30", "x"), june21_10h, kYearTol);
  EXPECT_NEAR(parse_date("2026-06-21T10:00:30.5Z", "x"), 2026.0 + (171.0 + (10.0 + 30.5 / 3600.0) / 24.0) / 365.0,
              kYearTol);
  // The offset moves the instant into the previous (or next) year; 2024 is a leap year.
  EXPECT_NEAR(parse_date("2025-01-01T01:00:00+02:00", "x"), 2024.0 + (365.0 + 23.0 / 24.0) / 366.0, kYearTol);
  EXPECT_NEAR(parse_date("2024-12-31T23:00:00-02:00", "x"), 2025.0 + (1.0 / 24.0) / 365.0, kYearTol);
  // A date alone is midnight, as before.
  EXPECT_EQ(parse_date("2026-06-21", "x"), 2026.0 + 171.0 / 365.0);
}

TEST(Dates, MalformedDateTimesAreRejectedWithTheText) {
  for (const char* bad : {"2026-06-21T25:00Z", "2026-06-21T10:61Z", "2026-06-21T10", "2026-06-21T10:00:00X",
                          "2026-06-21T10:00:00+2", "2026-06-21garbage", "2026-06-21T10:00:00.Z"}) {
    const std::string e = date_error(bad);
    EXPECT_NE(e.find(std::string("--date: date '") + bad + "'"), std::string::npos) << bad << ": " << e;
  }
}

TEST(Dates, EmptyIsAnErrorNotToday) {
  EXPECT_NE(date_error("").find("--date: the date is empty"), std::string::npos) << date_error("");
  EXPECT_NE(date_error("  ").find("empty"), std::string::npos);
  const auto r = run_cli({"field", "--lat", "10", "--lon", "10", "--date", ""});
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.err.find("empty"), std::string::npos) << r.err;
  EXPECT_EQ(run_cli({"grid", "--lat-range", "0:1:1", "--lon-range", "0:1:1", "--date", ""}).code, 2);
}

TEST(Dates, FarDatesAreRejectedEvenWithExtrapolate) {
  EXPECT_NE(date_error("1e308").find("outside the supported dates (1000 to 3000"), std::string::npos)
      << date_error("1e308");
  EXPECT_NE(date_error("-5000").find("outside the supported dates"), std::string::npos);
  const auto model = geomag::resolve_model("wmm2025");
  EXPECT_THROW(geomag::check_query(*model, 0, 0, 0, 1e308, true, "q"), InputError);
  const auto r = run_cli({"field", "--lat", "10", "--lon", "10", "--date", "1e308", "--extrapolate"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_NE(r.err.find("supported dates"), std::string::npos) << r.err;
  // Within the range, extrapolation still works.
  EXPECT_EQ(run_cli({"field", "--lat", "10", "--lon", "10", "--date", "2100", "--extrapolate"}).code, 0);
}

TEST(Dates, ADateOutsideTheModelNamesTheBuiltInModelThatCoversIt) {
  const auto r = run_cli({"field", "--lat", "10", "--lon", "10", "--date", "2021-06-01"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("the built-in igrf14 covers it"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--model igrf14"), std::string::npos) << r.err;
  EXPECT_LT(r.err.find("--model igrf14"), r.err.find("--extrapolate")) << r.err;
  EXPECT_EQ(r.err.find(": :"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("::"), std::string::npos) << r.err;
  // With igrf14 the date is valid.
  EXPECT_EQ(run_cli({"field", "--lat", "10", "--lon", "10", "--date", "2021-06-01", "--model", "igrf14"}).code, 0);
  // No built-in model covers 1850: only --extrapolate is offered.
  const auto old = run_cli({"field", "--lat", "10", "--lon", "10", "--date", "1850"});
  EXPECT_EQ(old.code, 2);
  EXPECT_EQ(old.err.find("covers it"), std::string::npos) << old.err;
  EXPECT_NE(old.err.find("--extrapolate"), std::string::npos) << old.err;
}

TEST(ModelNames, BuiltInNamesInAnyCase) {
  EXPECT_EQ(geomag::resolve_model("WMM2025"), geomag::resolve_model("wmm2025"));
  EXPECT_EQ(geomag::resolve_model("Igrf14"), geomag::resolve_model("igrf14"));
  const auto r = run_cli({"field", "--lat", "10", "--lon", "10", "--date", "2026", "--model", "WMMHR2025", "--json"});
  EXPECT_EQ(r.code, 0) << r.err;
}

TEST(CoefficientFiles, MagnitudesNoRealModelHasAreRejectedWithTheLine) {
  // tiny_degree2.cof with one coefficient (line 3) or rate (line 4) replaced.
  const std::string head = "   2030.0   TINY-2030   made-up-for-tests\n  1  0  -30000.0     0.0   10.0   0.0\n";
  const std::string tail =
      "  2  1    3000.0 -3000.0   -4.0  -25.0\n  2  2    1600.0  -800.0    2.0   -9.0\n"
      "999999999999999999999999999999999999999999999999\n";
  struct Case {
    std::string line3, line4, where, fragment;
  } cases[] = {
      {"  1  1   -1500.0  1e300    5.0  -20.0\n", "  2  0   -2500.0     0.0   -8.0   0.0\n", ":3:", "h 1e300 nT"},
      {"  1  1   -1500.0  4500.0    5.0  -20.0\n", "  2  0   -2500.0     0.0   -8e9   0.0\n", ":4:", "gdot -8e9 nT/yr"},
  };
  for (const auto& c : cases) {
    const TempFile f(head + c.line3 + c.line4 + tail, "bad.cof");
    try {
      geomag::read_model_file(f.path());
      ADD_FAILURE() << "accepted: " << c.fragment;
    } catch (const InputError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(f.path() + c.where), std::string::npos) << m;
      EXPECT_NE(m.find(c.fragment), std::string::npos) << m;
    }
    const auto r =
        run_cli({"grid", "--lat-range", "0:10:5", "--lon-range", "0:10:5", "--date", "2030.5", "--model", f.path()});
    EXPECT_EQ(r.code, 2);
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
  // An epoch outside the supported dates.
  const TempFile e("  1e300   TINY   x\n" + std::string("  1  0  -30000.0 0.0 10.0 0.0\n") +
                       "999999999999999999999999999999999999999999999999\n",
                   "epoch.cof");
  EXPECT_THROW(geomag::read_model_file(e.path()), InputError);
}

}  // namespace
}  // namespace maghead::test

namespace maghead::test {
namespace {

// Issue 14 item 10: coordinates as written, without float noise (0.1 * 3 = 0.30000000000000004).
TEST(CliGridStreaming, CoordinatesCarryNoFloatNoise) {
  const auto r =
      run_cli({"grid", "--lat-range", "0:0.5:0.1", "--lon-range", "-0.3:0.3:0.1", "--date", "2026", "--element", "D"});
  ASSERT_EQ(r.code, 0) << r.err;
  std::istringstream in(r.out);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> lats, lons;
  while (std::getline(in, line)) {
    const auto c1 = line.find(','), c2 = line.find(',', c1 + 1);
    lats.push_back(line.substr(0, c1));
    lons.push_back(line.substr(c1 + 1, c2 - c1 - 1));
  }
  ASSERT_EQ(lats.size(), 6u * 7u);
  const char* kLat[] = {"0", "0.1", "0.2", "0.3", "0.4", "0.5"};
  const char* kLon[] = {"-0.3", "-0.2", "-0.1", "0", "0.1", "0.2", "0.3"};
  for (std::size_t i = 0; i < lats.size(); ++i) {
    EXPECT_EQ(lats[i], kLat[i / 7]) << i;
    EXPECT_EQ(lons[i], kLon[i % 7]) << i;
  }
}

// The grid is computed in tiles of 2048 longitudes: rows wider than a tile come out whole and in order, and
// agree with the point path at the tile edges.
TEST(CliGridStreaming, RowsWiderThanATileAreWholeAndInOrder) {
  const auto r =
      run_cli({"grid", "--lat-range", "-10:10:10", "--lon-range", "0:359.9:0.1", "--date", "2026.5", "--element", "F"});
  ASSERT_EQ(r.code, 0) << r.err;
  std::istringstream in(r.out);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "lat_deg,lon_deg,F_nT");
  std::size_t n = 0;
  constexpr std::size_t kLon = 3600;
  while (std::getline(in, line)) {
    const auto c1 = line.find(','), c2 = line.find(',', c1 + 1);
    const std::size_t row = n / kLon, k = n % kLon;
    const double lat = -10.0 + 10.0 * static_cast<double>(row);
    double lat_read = 0, lon_read = 0, F = 0;
    ASSERT_EQ(parse_number(line.substr(0, c1), lat_read), NumberStatus::ok);
    ASSERT_EQ(parse_number(line.substr(c1 + 1, c2 - c1 - 1), lon_read), NumberStatus::ok);
    ASSERT_EQ(parse_number(line.substr(c2 + 1), F), NumberStatus::ok);
    ASSERT_EQ(lat_read, lat) << n;
    ASSERT_NEAR(lon_read, 0.1 * static_cast<double>(k), 1e-9) << n;  // in order
    if (k == 0 || k == 2047 || k == 2048 || k == kLon - 1) {         // tile edges: the point path's value
      const auto model = geomag::resolve_model("wmm2025");
      const auto p = geomag::evaluate(*model, lat, lon_read, 0.0, 2026.5);
      EXPECT_NEAR(F, p.F_nT, 1e-9) << line;
    }
    ++n;
  }
  EXPECT_EQ(n, 3u * kLon);
}

}  // namespace
}  // namespace maghead::test
