#pragma once
// Internal: the geomagnetic element columns that `field` (cmd_field.cpp) and `grid` (cmd_grid.cpp) write: their
// CSV and JSON keys in output order, the text of a value, the --element names, the default date, and the count of
// points in the caution and blackout zones.
#include <cstddef>
#include <iosfwd>
#include <string>
#include <vector>

#include "maghead/geomag.hpp"

namespace maghead::cli {

using geomag::FieldPoint;

// The element columns of the CSV outputs and the JSON keys, in output order (GV is optional, handled apart).
struct ElementColumn {
  const char* key;
  double FieldPoint::*member;
};
inline constexpr ElementColumn kMainElements[] = {{"X_nT", &FieldPoint::X_nT},  {"Y_nT", &FieldPoint::Y_nT},
                                                  {"Z_nT", &FieldPoint::Z_nT},  {"H_nT", &FieldPoint::H_nT},
                                                  {"F_nT", &FieldPoint::F_nT},  {"I_deg", &FieldPoint::I_deg},
                                                  {"D_deg", &FieldPoint::D_deg}};
inline constexpr ElementColumn kRates[] = {
    {"Xdot_nT_per_yr", &FieldPoint::Xdot_nT_per_yr},  {"Ydot_nT_per_yr", &FieldPoint::Ydot_nT_per_yr},
    {"Zdot_nT_per_yr", &FieldPoint::Zdot_nT_per_yr},  {"Hdot_nT_per_yr", &FieldPoint::Hdot_nT_per_yr},
    {"Fdot_nT_per_yr", &FieldPoint::Fdot_nT_per_yr},  {"Idot_deg_per_yr", &FieldPoint::Idot_deg_per_yr},
    {"Ddot_deg_per_yr", &FieldPoint::Ddot_deg_per_yr}};
// The uncertainty columns of field --input: the --json object's `uncertainty` block flattened ("uncertainty_D_deg"
// for uncertainty.D_deg), empty for a model without an error model.
struct UncertaintyColumn {
  const char* key;
  double geomag::Uncertainty::*member;
};
inline constexpr UncertaintyColumn kUncertainty[] = {
    {"uncertainty_X_nT", &geomag::Uncertainty::X_nT},  {"uncertainty_Y_nT", &geomag::Uncertainty::Y_nT},
    {"uncertainty_Z_nT", &geomag::Uncertainty::Z_nT},  {"uncertainty_H_nT", &geomag::Uncertainty::H_nT},
    {"uncertainty_F_nT", &geomag::Uncertainty::F_nT},  {"uncertainty_I_deg", &geomag::Uncertainty::I_deg},
    {"uncertainty_D_deg", &geomag::Uncertainty::D_deg}};
inline constexpr const char* kGvKey = "GV_deg";
inline constexpr const char* kZoneKey = "zone";

/// All element columns: X..D, GV, rates, zone.
std::vector<std::string> all_element_keys();
/// The CSV text of one element column (empty GV outside |lat| >= 55 deg); InputError for an unknown key.
std::string element_text(const FieldPoint& p, const std::string& key);
/// "--element D" accepts the JSON key ("D_deg") or its short name ("D", "Ddot", "GV", "zone"); InputError else.
std::string element_key(const std::string& name);
/// Today's date (UTC) as a decimal year, the default of --date.
double today_decimal_year();

/// Points in the caution and blackout zones, and where the first was; warn() prints one warning for them all.
struct ZoneCount {
  std::size_t caution = 0, blackout = 0;
  std::string first_where;
  void add(geomag::Zone z, const std::string& where);
  void warn(std::ostream& err) const;
};

}  // namespace maghead::cli
