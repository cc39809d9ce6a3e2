#pragma once
// Reading the official test tables carried in tests/data/geomag/*.csv (our own CSV layout, see README.md there)
// and checking a model against them to the printed precision of each figure.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "maghead/conventions.hpp"
#include "maghead/csv.hpp"
#include "maghead/geomag.hpp"

namespace maghead::test {

/// One published figure: its value and the number of decimals it was printed with.
struct Figure {
  double value = 0;
  int decimals = 0;
  bool empty = false;
};

struct ReferenceRow {
  std::size_t line = 0;
  std::map<std::string, Figure> figures;
  double get(const std::string& k) const { return figures.at(k).value; }
};

inline std::vector<ReferenceRow> load_reference(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  CsvReader csv(in, path);
  std::vector<ReferenceRow> rows;
  while (csv.next()) {
    ReferenceRow r;
    r.line = csv.line_number();
    for (std::size_t i = 0; i < csv.size(); ++i) {
      const std::string_view text = csv.field(i);
      Figure f;
      f.empty = text.empty();
      if (!f.empty) {
        EXPECT_EQ(parse_number(text, f.value), NumberStatus::ok) << csv.where() << text;
        const auto dot = text.find('.');
        f.decimals = dot == std::string_view::npos ? 0 : static_cast<int>(text.size() - dot - 1);
      }
      r.figures[csv.header()[i]] = f;
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

/// Our value of a column of the reference tables.
inline double element_value(const geomag::FieldPoint& p, const std::string& column) {
  const std::map<std::string, double> v{{"X_nT", p.X_nT},
                                        {"Y_nT", p.Y_nT},
                                        {"Z_nT", p.Z_nT},
                                        {"H_nT", p.H_nT},
                                        {"F_nT", p.F_nT},
                                        {"I_deg", p.I_deg},
                                        {"D_deg", p.D_deg},
                                        {"GV_deg", p.GV_deg.value_or(0.0)},
                                        {"Xdot_nT_per_yr", p.Xdot_nT_per_yr},
                                        {"Ydot_nT_per_yr", p.Ydot_nT_per_yr},
                                        {"Zdot_nT_per_yr", p.Zdot_nT_per_yr},
                                        {"Hdot_nT_per_yr", p.Hdot_nT_per_yr},
                                        {"Fdot_nT_per_yr", p.Fdot_nT_per_yr},
                                        {"Idot_deg_per_yr", p.Idot_deg_per_yr},
                                        {"Ddot_deg_per_yr", p.Ddot_deg_per_yr},
                                        {"Idot_arcmin_per_yr", 60.0 * p.Idot_deg_per_yr},
                                        {"Ddot_arcmin_per_yr", 60.0 * p.Ddot_deg_per_yr}};
  return v.at(column);
}

// A printed figure with d decimals is the true value rounded: |ours - printed| <= 0.5 * 10^-d. The slack covers
// the last-bit differences between our arithmetic and the reference program's (1e-7 of a printed unit is far
// below any printed digit and far above double rounding at these magnitudes).
inline double printed_tolerance(int decimals) { return 0.5 * std::pow(10.0, -decimals) * (1.0 + 1e-7) + 1e-9; }

/// Checks every figure of every row; `override_tol` gives a fixed tolerance for named columns.
/// Returns the number of figures compared.
inline int check_reference(const geomag::Model& model, const std::vector<ReferenceRow>& rows,
                           const std::map<std::string, double>& override_tol = {}) {
  int compared = 0;
  for (const ReferenceRow& r : rows) {
    const double lat = r.get("lat_deg"), lon = r.get("lon_deg");
    const geomag::FieldPoint p = geomag::evaluate(model, lat, lon, r.get("height_km"), r.get("date"));
    for (const auto& [column, fig] : r.figures) {
      if (column == "date" || column == "height_km" || column == "lat_deg" || column == "lon_deg") continue;
      if (column == "GV_deg") {
        EXPECT_EQ(p.GV_deg.has_value(), !fig.empty) << "line " << r.line;
        if (fig.empty) {  // published NaN: compared as "undefined"
          ++compared;
          continue;
        }
      }
      const auto o = override_tol.find(column);
      const double tol = o != override_tol.end() ? o->second : printed_tolerance(fig.decimals);
      double diff = element_value(p, column) - fig.value;
      if (column == "D_deg" || column == "GV_deg") diff = wrap_difference_deg(diff);
      EXPECT_LE(std::abs(diff), tol) << "line " << r.line << " " << column << ": ours " << element_value(p, column)
                                     << ", published " << fig.value;
      ++compared;
    }
  }
  return compared;
}

}  // namespace maghead::test
