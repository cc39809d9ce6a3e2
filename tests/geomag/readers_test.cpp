// NOAA .COF and IAGA table readers: good files (hand-made tiny models, published files when present) and every
// kind of malformed file, rejected with file, line and reason.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "maghead/geomag/model.hpp"
#include "maghead/geomag/readers.hpp"
#include "test_support.hpp"

namespace maghead::test {
namespace {

using geomag::read_model_file;

std::string error_of(const std::string& path) {
  try {
    read_model_file(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(CofReader, ReadsTheTinyModel) {
  const auto d = read_model_file(test_data("geomag/tiny_degree2.cof"));
  EXPECT_EQ(d.name, "TINY-2030");
  EXPECT_EQ(d.degree, 2);
  ASSERT_EQ(d.epochs_yr.size(), 1u);
  EXPECT_EQ(d.epochs_yr[0], 2030.0);
  EXPECT_EQ(d.valid_from_yr, 2030.0);
  EXPECT_EQ(d.valid_to_yr, 2035.0);
  ASSERT_EQ(d.epoch_terms[0].size(), 5u);
  const auto& t = d.epoch_terms[0][3];  // n = 2, m = 1 as typed in the file
  EXPECT_EQ(t.n, 2);
  EXPECT_EQ(t.m, 1);
  EXPECT_EQ(t.g, 3000.0);
  EXPECT_EQ(t.h, -3000.0);
  EXPECT_EQ(t.gdot, -4.0);
  EXPECT_EQ(t.hdot, -25.0);
}

struct BadCase {
  const char* file;
  const char* line;    // ":N:" expected in the message
  const char* reason;  // expected fragment
};

class BadFiles : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadFiles, AreRejectedWithFileLineAndReason) {
  const BadCase& c = GetParam();
  const std::string path = test_data(std::string("geomag/bad/") + c.file);
  const std::string msg = error_of(path);
  EXPECT_NE(msg.find(path + c.line), std::string::npos) << msg;
  EXPECT_NE(msg.find(c.reason), std::string::npos) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
}

INSTANTIATE_TEST_SUITE_P(Geomag, BadFiles,
                         ::testing::Values(BadCase{"truncated.cof", ":5:", "expected 6 fields"},
                                           BadCase{"missing_terminator.cof", ":6:", "missing terminator"},
                                           BadCase{"wrong_order.cof", ":4:",
                                                   "wrong degree order: expected (n, m) = (2, 0), got (n, m) = (2, 1)"},
                                           BadCase{"non_numeric.cof", ":4:", "g '-25x0.0': not a number"},
                                           BadCase{"duplicated.cof", ":4:", "duplicated (n, m) = (1, 1)"},
                                           BadCase{"igrf_truncated.txt", ":9:", "degree 2 is incomplete"},
                                           BadCase{"igrf_h_for_m0.txt", ":7:", "h is not defined for m = 0"},
                                           BadCase{"igrf_non_numeric.txt", ":8:", "coefficient '29,80': not a number"},
                                           BadCase{"igrf_duplicated.txt", ":5:", "duplicated g(n, m) = (1, 0)"},
                                           BadCase{"igrf_second_column_line.txt",
                                                   ":6:", "second column line; the first is line 3"}));

TEST(IgrfReader, ReadsEpochsAndSecularVariation) {
  const auto d = read_model_file(test_data("geomag/tiny_igrf.txt"));
  EXPECT_EQ(d.name, "tiny_igrf");
  EXPECT_EQ(d.degree, 2);
  ASSERT_EQ(d.epochs_yr, (std::vector<double>{2030.0, 2035.0}));
  EXPECT_EQ(d.valid_from_yr, 2030.0);
  EXPECT_EQ(d.valid_to_yr, 2040.0);
  const auto& a = d.epoch_terms[0][3];  // (n, m) = (2, 1) at 2030
  const auto& b = d.epoch_terms[1][3];  // at 2035, with the SV after 2035
  EXPECT_EQ(a.n, 2);
  EXPECT_EQ(a.m, 1);
  EXPECT_EQ(a.g, 3000.0);
  EXPECT_EQ(b.h, -3125.0);
  EXPECT_EQ(b.hdot, -25.0);
}

// The field is linear in the coefficients, so linear interpolation of the coefficients between epochs gives the
// linear interpolation of the field vectors, with the epoch-difference rate; after the last epoch the SV applies.
TEST(IgrfReader, InterpolatesBetweenEpochsAndExtrapolatesWithSv) {
  constexpr double kTol_nT = 1e-9;  // a few ulps of 3e4 nT
  const auto m = geomag::resolve_model(test_data("geomag/tiny_igrf.txt"));
  const double lat = 0.6, lon = -1.1, h = 3.0;
  const auto a = m->field(lat, lon, h, 2030.0), b = m->field(lat, lon, h, 2035.0), mid = m->field(lat, lon, h, 2032.5);
  EXPECT_NEAR(mid.X_nT, 0.5 * (a.X_nT + b.X_nT), kTol_nT);
  EXPECT_NEAR(mid.Z_nT, 0.5 * (a.Z_nT + b.Z_nT), kTol_nT);
  EXPECT_NEAR(mid.Ydot_nT_per_yr, (b.Y_nT - a.Y_nT) / 5.0, kTol_nT);
  const auto later = m->field(lat, lon, h, 2037.0);
  EXPECT_NEAR(later.Y_nT, b.Y_nT + 2.0 * b.Ydot_nT_per_yr, kTol_nT);
  EXPECT_NEAR(later.Ydot_nT_per_yr, b.Ydot_nT_per_yr, kTol_nT);
}

// Headers with other spacing (the CIRES Python distribution's WMM.COF) read to the same model.
TEST(CofReader, HeaderSpacingVariantGivesTheSameModel) {
  const std::string variant = shared_file("geomag/variants/WMM2025.COF.cires-python-header-variant");
  if (variant.empty()) GTEST_SKIP() << "../shared/geomag/variants not present";
  const auto a = geomag::resolve_model(variant);
  const auto b = geomag::resolve_model("wmm2025");
  const auto pa = geomag::evaluate(*a, 12.0, 34.0, 5.0, 2026.5), pb = geomag::evaluate(*b, 12.0, 34.0, 5.0, 2026.5);
  EXPECT_EQ(pa.X_nT, pb.X_nT);
  EXPECT_EQ(pa.Zdot_nT_per_yr, pb.Zdot_nT_per_yr);
}

// The built-in tables equal the published files read at run time (the generator used these readers).
TEST(BuiltinTables, EqualThePublishedFiles) {
  const struct {
    const char* name;
    const char* file;
  } cases[] = {
      {"wmm2025", "geomag/WMM2025.COF"}, {"wmmhr2025", "geomag/WMMHR2025.COF"}, {"igrf14", "geomag/igrf14coeffs.txt"}};
  for (const auto& c : cases) {
    const std::string path = shared_file(c.file);
    if (path.empty()) GTEST_SKIP() << c.file << " not present";
    const auto file = read_model_file(path);
    const auto& built = geomag::resolve_model(c.name)->data();
    ASSERT_EQ(file.degree, built.degree) << c.name;
    ASSERT_EQ(file.epochs_yr, built.epochs_yr) << c.name;
    for (std::size_t k = 0; k < file.epochs_yr.size(); ++k) {
      ASSERT_EQ(file.epoch_terms[k].size(), built.epoch_terms[k].size());
      for (std::size_t i = 0; i < file.epoch_terms[k].size(); ++i) {
        const auto &x = file.epoch_terms[k][i], &y = built.epoch_terms[k][i];
        EXPECT_TRUE(x.n == y.n && x.m == y.m && x.g == y.g && x.h == y.h) << c.name << " " << x.n << " " << x.m;
        if (k + 1 == file.epochs_yr.size()) {
          EXPECT_TRUE(x.gdot == y.gdot && x.hdot == y.hdot);
        }
      }
    }
  }
}

}  // namespace
}  // namespace maghead::test
