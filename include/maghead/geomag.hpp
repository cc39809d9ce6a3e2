#pragma once
/// @file geomag.hpp
/// Geomagnetic models (WMM2025, WMMHR2025, IGRF-14 built in; NOAA .COF and IAGA coefficient files read at run time):
/// the Earth's field, its annual rates and its uncertainty at a WGS84 position and a date.
///
/// Output frame: geodetic NED at the point (X north, Y east, Z down), in nanotesla; angles in degrees
/// (this header is an "edge": its inputs and outputs are in the units of the model reports).
///
/// This header is the stable entry point used by the rest of maghead (heading pipeline, calibration, budget,
/// scenario). The engine, model and reader layers have their own headers under maghead/geomag/.
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "maghead/error.hpp"

namespace maghead {
struct ModelFieldQuery;  // maghead/scenario.hpp
}

namespace maghead::geomag {

/// 1-sigma uncertainty of each element from the model's published error model (WMM/WMMHR); for models without
/// one (IGRF, user files) `available` is false and the values are 0.
struct Uncertainty {
  bool available = false;
  double X_nT = 0, Y_nT = 0, Z_nT = 0, H_nT = 0, F_nT = 0, I_deg = 0, D_deg = 0;
};

/// Caution / blackout zones of the WMM: blackout where H <= 2000 nT, caution where 2000 < H <= 6000 nT.
enum class Zone { ok, caution, blackout };
const char* zone_name(Zone z) noexcept;  ///< "ok", "caution", "blackout"

/// The magnetic elements and their annual rates at one point.
struct FieldPoint {
  double X_nT = 0, Y_nT = 0, Z_nT = 0, H_nT = 0, F_nT = 0;
  double I_deg = 0;              ///< inclination (dip), positive down
  double D_deg = 0;              ///< declination, positive east
  std::optional<double> GV_deg;  ///< grid variation, defined for |lat| >= 55 deg only
  double Xdot_nT_per_yr = 0, Ydot_nT_per_yr = 0, Zdot_nT_per_yr = 0, Hdot_nT_per_yr = 0, Fdot_nT_per_yr = 0;
  double Idot_deg_per_yr = 0, Ddot_deg_per_yr = 0;
  Uncertainty uncertainty;
  Zone zone = Zone::ok;
};

class Model;  // defined in maghead/geomag/model.hpp

/// A built-in model by name ("wmm2025", "wmmhr2025", "igrf14", in any letter case), or a model read from a coefficient
/// file when `name_or_path` is not a built-in name. Throws InputError (unknown name, unreadable or malformed file).
/// Built-in models are created once and shared.
std::shared_ptr<const Model> resolve_model(const std::string& name_or_path);

/// The default model name: "wmm2025".
inline constexpr std::string_view kDefaultModel = "wmm2025";

/// Dates accepted anywhere, --extrapolate included (decimal years): a model's secular variation says nothing
/// about centuries away, and far dates would overflow the evaluation.
inline constexpr double kMinDecimalYear = 1000.0;
inline constexpr double kMaxDecimalYear = 3000.0;

/// Decimal year from "2025.5" or an ISO 8601 date or date-time: "YYYY-MM-DD", "YYYY-MM-DDTHH:MM[:SS[.fff]]" with an
/// optional zone "Z", "+HH:MM", "+HHMM" or "+HH" (none: UTC), T or a space between date and time. The decimal year
/// of the UTC instant is year + (day_of_year - 1 + seconds_of_day / 86400) / days_in_year (NOAA's convention for
/// dates, with the time of day). Throws InputError prefixed with `where` for anything else, an empty text, or a
/// date outside [kMinDecimalYear, kMaxDecimalYear].
double parse_date(std::string_view text, const std::string& where);

/// A date outside a model's validity without `extrapolate` (check_query). The message says what is wrong (and
/// names a built-in model that covers the date); the caller says how to change it (the CLI: --extrapolate; a
/// scenario file: "extrapolate": true).
class OutsideValidity : public InputError {
 public:
  using InputError::InputError;
};

/// Validity of a query: latitude in [-90, 90], finite longitude, height in [-10, 1000] km, the date within
/// [kMinDecimalYear, kMaxDecimalYear] (even with `extrapolate`) and inside the model's validity unless
/// `extrapolate`. Throws InputError prefixed with `where`, giving the valid range (OutsideValidity for the model's
/// validity).
void check_query(const Model& m, double lat_deg, double lon_deg, double height_km, double decimal_year,
                 bool extrapolate, const std::string& where);

/// Evaluates the model (no checks: call check_query first for user input).
FieldPoint evaluate(const Model& m, double lat_deg, double lon_deg, double height_km, double decimal_year);

/// One evaluation of a model for user input: the model, the date as a decimal year and the elements.
struct Lookup {
  std::shared_ptr<const Model> model;
  double decimal_year = 0.0;
  FieldPoint point;
};

/// The model lookup: resolve_model(model), parse_date(date), check_query, evaluate. Throws InputError prefixed
/// with `where` (OutsideValidity for a date outside the model's validity without `extrapolate`).
Lookup lookup(const std::string& model, double lat_deg, double lon_deg, double height_km, std::string_view date,
              bool extrapolate, const std::string& where);
/// The same with an already resolved model.
Lookup lookup(std::shared_ptr<const Model> model, double lat_deg, double lon_deg, double height_km,
              std::string_view date, bool extrapolate, const std::string& where);

}  // namespace maghead::geomag

namespace maghead {

/// A scenario's model-based Earth field in the scenario's units: B_E in uT, declination and dip in radians.
struct ModelElements {
  double F_uT = 0.0;
  double declination_rad = 0.0;
  double dip_rad = 0.0;
};

/// Evaluates the model of a scenario's `earth_field: {"model": ...}` block (geomag::lookup). Throws InputError
/// prefixed with `where`.
ModelElements evaluate_scenario_model(const ModelFieldQuery& q, const std::string& where);

}  // namespace maghead

namespace maghead::geomag {

/// The model's name and validity (for messages and JSON output).
std::string model_name(const Model& m);
double valid_from(const Model& m);
double valid_to(const Model& m);

}  // namespace maghead::geomag
