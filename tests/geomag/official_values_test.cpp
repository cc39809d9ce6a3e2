// The official test tables (carried in tests/data/geomag, see README.md there) reproduced to their printed precision.
#include <gtest/gtest.h>

#include "maghead/geomag.hpp"
#include "maghead/geomag/model.hpp"
#include "maghead/geomag/readers.hpp"
#include "reference_table.hpp"
#include "test_support.hpp"

namespace maghead::test {
namespace {

// The 100-point files print 6 decimals, but their X column carries about 7.2e-4 nT of noise (every independent
// implementation differs from it by up to that; ../shared/geomag/PROVENANCE.md and the issue): X, H and F at
// 1e-3 nT. The noise reaches Z through the rotation from geocentric to geodetic axes, Z = X_s sin(psi) + ...,
// with |psi| <= 0.19 deg: 1e-3 nT * sin(0.19 deg) = 3.4e-6 nT, plus the printed 0.5e-6: 4e-6 nT. The rates that
// combine Xdot (Xdot, Hdot, Fdot) carry the same source's noise at the 1e-6 nT/yr level (PROVENANCE: independent
// implementations agree with the rates to 1e-6): printed 0.5e-6 + 1.5e-6 = 2e-6 nT/yr. Y, Ydot, Zdot, I, D and
// their rates are held to the printed precision.
constexpr double kNoisyColumnTol_nT = 1e-3;
constexpr double kNoisyZTol_nT = 4e-6;
constexpr double kNoisyRateTol_nT_per_yr = 2e-6;
const std::map<std::string, double> kHundredPointTol{{"X_nT", kNoisyColumnTol_nT},
                                                     {"H_nT", kNoisyColumnTol_nT},
                                                     {"F_nT", kNoisyColumnTol_nT},
                                                     {"Z_nT", kNoisyZTol_nT},
                                                     {"Xdot_nT_per_yr", kNoisyRateTol_nT_per_yr},
                                                     {"Hdot_nT_per_yr", kNoisyRateTol_nT_per_yr},
                                                     {"Fdot_nT_per_yr", kNoisyRateTol_nT_per_yr}};

struct Table {
  const char* file;   // in tests/data/geomag
  const char* model;  // built-in model
  std::size_t rows;
  int figures_per_row;
  bool hundred_point;  // the 100-point layout and its noisy columns
};

class OfficialTable : public ::testing::TestWithParam<Table> {};

TEST_P(OfficialTable, ReproducesEveryRow) {
  const Table& t = GetParam();
  const auto rows = load_reference(test_data(std::string("geomag/") + t.file));
  ASSERT_EQ(rows.size(), t.rows);
  const auto tol = t.hundred_point ? kHundredPointTol : std::map<std::string, double>{};
  EXPECT_EQ(check_reference(*geomag::resolve_model(t.model), rows, tol), int(t.rows) * t.figures_per_row);
}

// Report tables: X Y Z H F I D GV + 7 rates; 100-point tables: no GV; IGRF: no GV.
INSTANTIATE_TEST_SUITE_P(Geomag, OfficialTable,
                         ::testing::Values(Table{"wmm2025_report_12pt.csv", "wmm2025", 12, 15, false},
                                           Table{"wmm2025_100pt.csv", "wmm2025", 100, 14, true},
                                           Table{"wmmhr2025_report_12pt.csv", "wmmhr2025", 12, 15, false},
                                           Table{"wmmhr2025_100pt.csv", "wmmhr2025", 100, 14, true},
                                           Table{"igrf14_16pt.csv", "igrf14", 16, 14, false}));

// WMM2020 through the .COF reader, from the published file in ../shared (skipped without it).
TEST(OfficialValues, Wmm2020FromCofFile) {
  const std::string cof = shared_file("geomag/WMM2020.COF");
  if (cof.empty()) GTEST_SKIP() << "../shared/geomag/WMM2020.COF not present";
  const auto model = geomag::resolve_model(cof);
  EXPECT_EQ(geomag::model_name(*model), "WMM-2020");
  const auto rows = load_reference(test_data("geomag/wmm2020_100pt.csv"));
  ASSERT_EQ(rows.size(), 100u);
  EXPECT_EQ(check_reference(*model, rows), 100 * 14);
}

// IGRF-14 read at run time from the published IAGA table gives the same figures as the built-in table.
TEST(OfficialValues, Igrf14FromIagaFile) {
  const std::string table = shared_file("geomag/igrf14coeffs.txt");
  if (table.empty()) GTEST_SKIP() << "../shared/geomag/igrf14coeffs.txt not present";
  const auto rows = load_reference(test_data("geomag/igrf14_16pt.csv"));
  EXPECT_EQ(check_reference(*geomag::resolve_model(table), rows), 16 * 14);
}

}  // namespace
}  // namespace maghead::test
