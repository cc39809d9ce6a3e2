// The options and the --json-summary of `maghead heading` (heading_options.hpp).
#include "heading_options.hpp"

#include <fmt/format.h>

#include <cmath>

#include "maghead/error.hpp"
#include "output.hpp"

namespace maghead::cli {

nlohmann::json summary_json(const Summary& s, std::size_t bad_rows, const HeadingOptions& o, const std::string& input,
                            const HeadingPipeline& p, const ReferencePolicy& refs) {
  nlohmann::json flags = nlohmann::json::object();
  for (int i = 0; i < kFlagCount; ++i) flags[flag_name(i)] = s.stats.flag_count(i);
  nlohmann::json heading = nlohmann::json::object();
  if (s.stats.computed() > 0) {
    if (s.stats.headed() > 0) {
      heading["circular_mean_true_heading_deg"] = s.stats.circular_mean_heading_deg();
      heading["circular_std_deg"] = s.stats.circular_std_deg();
    }
    heading["mean_field_norm"] = s.stats.mean_field_norm();
    heading["min_field_norm"] = s.stats.min_field_norm();
    heading["max_field_norm"] = s.stats.max_field_norm();
    if (s.stats.dipped() > 0) heading["mean_dip_deg"] = s.stats.mean_dip_deg();
  }
  ReferencePolicy::Names names;  // the options that give each reference
  names.declination = "--declination-deg";
  names.field_norm = "--field-norm";
  names.point = "--lat/--lon/--date";
  const ReferencePolicy::Description d = refs.describe(names);
  const auto& th = p.settings().thresholds;
  nlohmann::json settings = {
      {"input", input},
      {"sensor_axes", p.settings().axes.spec},
      {"mag_axes", p.settings().mag_axes.spec},
      {"attitude_source", o.attitude},
      {"calibration", o.calibration.empty() ? nlohmann::json(nullptr) : nlohmann::json(o.calibration)},
      {"declination_source", d.declination},
      {"thresholds",
       {{"norm_tol", th.norm_tol},
        {"dip_tol_deg", rad_to_deg(th.dip_tol_rad)},
        {"tilt_tol", th.tilt_tol},
        {"weak_h", th.weak_h}}},
      {"references",
       {{"field_norm", p.reference_field_norm()},
        {"dip_deg", rad_to_deg(p.reference_dip_rad())},
        {"gravity", p.reference_gravity()},
        {"field_norm_source", d.field_norm},
        {"dip_source", d.dip}}}};
  if (refs.uses_model()) {
    settings["model"] = refs.model_name();
    settings["model_evaluations"] = refs.model_evaluations();
  }
  return {{"rows", s.rows}, {"bad_rows", bad_rows}, {"flagged_rows", s.stats.flagged()},
          {"flags", flags}, {"heading", heading},   {"settings", settings}};
}

namespace {

void require_positive(double v, const char* option) {
  if (!(std::isfinite(v) && v > 0.0))
    throw InputError(fmt::format("{} must be a finite number > 0 (got {})", option, round_trip(v)));
}

}  // namespace

void check_heading_options(const HeadingOptions& o) {
  require_positive(o.thresholds.norm_tol, "--norm-tol");
  require_positive(o.dip_tol_deg, "--dip-tol-deg");
  require_positive(o.thresholds.tilt_tol, "--tilt-tol");
  require_positive(o.thresholds.weak_h, "--weak-h");
  if (o.field_norm_opt->count()) require_positive(o.field_norm, "--field-norm");
  if (o.gravity_opt->count()) require_positive(o.gravity, "--gravity");
  if (o.dip_opt->count() && !(std::abs(o.dip_deg) <= 90.0))
    throw InputError(fmt::format("--dip-deg must be in [-90, 90] (got {})", round_trip(o.dip_deg)));
  if (o.declination_opt->count() && !std::isfinite(o.declination_deg))
    throw InputError(fmt::format("--declination-deg must be finite (got {})", round_trip(o.declination_deg)));
}

CLI::App* add_heading_options(CLI::App& app, HeadingOptions& o) {
  CLI::App* c =
      app.add_subcommand("heading", "True heading, roll, pitch and disturbance flags for every row of a CSV log");
  c->add_option("--input,input", o.input,
                "Input CSV ('-': standard input): mx,my,mz and ax,ay,az or roll_deg,pitch_deg (docs/heading.md); "
                "also the first positional argument")
      ->required();
  c->add_option("--output", o.output,
                "Output CSV (default or '-': stdout; with --json-summary and no --output, no CSV)");
  c->add_option("--calibration", o.calibration, "Calibration JSON (hard_iron, soft_iron or correction; sensor axes)");
  o.declination_opt = c->add_option("--declination-deg", o.declination_deg, "Declination, deg, positive east");
  o.lat_opt = c->add_option("--lat", o.lat_deg, "Latitude for the geomagnetic model, deg (WGS84)");
  o.lon_opt = c->add_option("--lon", o.lon_deg, "Longitude for the geomagnetic model, deg");
  o.height_opt = c->add_option("--height-km", o.height_km, "Height above the WGS84 ellipsoid, km (default 0)");
  o.date_opt = c->add_option("--date", o.date, "Date: decimal year (2025.5) or YYYY-MM-DD");
  o.model_opt = c->add_option("--geomag-model,--model", o.model,
                              "Geomagnetic model: wmm2025 (default), wmmhr2025, igrf14 or a file");
  c->add_flag("--extrapolate", o.extrapolate, "Allow dates outside the model's validity");
  c->add_option("--sensor-axes", o.sensor_axes,
                "Sensor axes along body forward,right,down, e.g. x,-y,-z (default x,y,z)");
  c->add_option("--mag-axes", o.mag_axes,
                "The magnetometer's axes along the sensor's x,y,z, for a magnetometer on its own chip (MPU-9250: "
                "y,x,-z; ICM-20948: x,-y,-z; default x,y,z)");
  c->add_option("--columns", o.columns, "Column roles: role=Header Name,... (e.g. mx=Magnetometer X (uT))");
  c->add_option("--attitude", o.attitude, "Attitude source: auto (accelerometer if present), accel, columns")
      ->check(CLI::IsMember({"auto", "accel", "columns"}));
  c->add_flag("--json-summary", o.json_summary, "Print counts per flag, heading statistics and the settings (JSON)");
  c->add_option("--norm-tol", o.thresholds.norm_tol,
                "norm flag: |field_norm - reference| / reference above this (0.06)");
  c->add_option("--dip-tol-deg", o.dip_tol_deg, "dip flag: |dip - reference dip| above this, deg (4)");
  c->add_option("--tilt-tol", o.thresholds.tilt_tol, "tilt flag: | |f| - g | / g above this (0.05)");
  c->add_option("--weak-h", o.thresholds.weak_h, "weak_h flag: horizontal_field / reference norm below this (0.15)");
  o.field_norm_opt =
      c->add_option("--field-norm,--field-magnitude", o.field_norm,
                    "Reference field norm, data units (default: the calibration's field_magnitude, else a running "
                    "estimate)");
  o.dip_opt = c->add_option("--dip-deg", o.dip_deg, "Reference dip, deg (default: the model's, else running estimate)");
  o.gravity_opt =
      c->add_option("--gravity", o.gravity, "1 g in accelerometer units (default: 9.80665 or 1, from the data)");
  c->add_option("--decimals", o.decimals, "Digits after the decimal point in the output (default 6)")
      ->check(CLI::Range(0, 12));
  c->add_option("--max-messages", o.max_messages, "Bad rows listed on stderr (default 20; all are counted)");
  c->add_option("--threads", o.threads,
                "1: read and compute in turn on one thread; 2 (default): reading on a second thread")
      ->check(CLI::Range(1, 2));
  return c;
}

}  // namespace maghead::cli
