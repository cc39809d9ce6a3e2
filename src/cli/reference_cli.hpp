#pragma once
// The reference options that `heading` and `ahrs` share (--declination-deg, --field-norm, --dip-deg, the
// calibration's field_magnitude, --model/--extrapolate, --lat/--lon/--height-km/--date), read from a command's
// option struct (the same member names in both) into the library's ReferenceOptions.
#include <CLI/CLI.hpp>
#include <memory>
#include <optional>
#include <string>

#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "maghead/reference_policy.hpp"

namespace maghead::cli {

/// Adds the site options of the geomagnetic model (--lat, --lon, --height-km, --date, --model/--geomag-model,
/// --extrapolate) to a command whose option struct has the members lat_deg, lon_deg, height_km, date, model,
/// extrapolate and lat_opt, lon_opt, date_opt, model_opt. lat_help and height_help say what the command uses them
/// for.
template <class Options>
void add_site_options(CLI::App* c, Options& o, const char* lat_help, const char* height_help) {
  o.lat_opt = c->add_option("--lat", o.lat_deg, lat_help);
  o.lon_opt = c->add_option("--lon", o.lon_deg, "Longitude, deg");
  c->add_option("--height-km", o.height_km, height_help);
  o.date_opt = c->add_option("--date", o.date, "Date, decimal year or YYYY-MM-DD");
  o.model_opt = c->add_option("--model,--geomag-model", o.model, "Geomagnetic model (name or coefficient file)");
  c->add_flag("--extrapolate", o.extrapolate, "Allow a date outside the model's validity");
}

/// calibration_F: the calibration file's field_magnitude, if any; per_row: the input has lat_deg/lon_deg/date.
template <class Options>
ReferenceOptions reference_options(const Options& o, std::optional<double> calibration_F, bool per_row) {
  ReferenceOptions r;
  if (o.declination_opt->count()) r.declination_rad = deg_to_rad(o.declination_deg);
  if (o.field_norm_opt->count()) r.field_norm = o.field_norm;
  if (o.dip_opt->count()) r.dip_rad = deg_to_rad(o.dip_deg);
  if (!o.field_norm_opt->count()) r.calibration_field_magnitude = calibration_F;
  r.model = o.model;
  r.extrapolate = o.extrapolate;
  if (o.lat_opt->count() || o.lon_opt->count() || o.date_opt->count())
    r.point = ReferenceOptions::Point{o.lat_deg, o.lon_deg, o.height_km, o.date};
  r.per_sample_points = per_row && !r.declination_rad;
  return r;
}

/// The reference policy of a command: checks the option combinations (InputError: --declination-deg with a
/// position, a partial position, a position on the command line and in the input's columns, --model without any
/// position), then builds the policy. input_name: for the messages; per_row: the input has lat_deg/lon_deg/date.
template <class Options>
std::unique_ptr<ReferencePolicy> make_reference_policy(const Options& o, std::optional<double> calibration_F,
                                                       const std::string& input_name, bool per_row) {
  const bool fixed_point = o.lat_opt->count() || o.lon_opt->count() || o.date_opt->count();
  if (o.declination_opt->count()) {
    if (fixed_point) throw InputError("give either --declination-deg or --lat/--lon/--date, not both");
  } else if (fixed_point) {
    if (!o.lat_opt->count() || !o.lon_opt->count() || !o.date_opt->count())
      throw InputError("the geomagnetic model needs all of --lat, --lon and --date");
    if (per_row)
      throw InputError(input_name + ": has lat_deg/lon_deg/date columns: drop --lat/--lon/--date to use them");
  } else if (!per_row && o.model_opt->count()) {
    throw InputError("--model needs --lat, --lon and --date, or lat_deg/lon_deg/date columns in the input");
  }
  return std::make_unique<ReferencePolicy>(reference_options(o, calibration_F, per_row),
                                           "--lat/--lon/--height-km/--date");
}

}  // namespace maghead::cli
