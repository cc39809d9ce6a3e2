#pragma once
// Internal: the options of `maghead heading`, its output columns and its --json-summary (cmd_heading.cpp runs it).
#include <CLI/CLI.hpp>
#include <array>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "maghead/conventions.hpp"
#include "maghead/geomag.hpp"
#include "maghead/heading_stats.hpp"
#include "maghead/pipeline.hpp"
#include "maghead/reference_policy.hpp"

namespace maghead::cli {

struct HeadingOptions {
  std::string input, output, calibration, columns, model{geomag::kDefaultModel}, date;
  std::string sensor_axes = "x,y,z", mag_axes = "x,y,z", attitude = "auto";
  double declination_deg = 0.0, lat_deg = 0.0, lon_deg = 0.0, height_km = 0.0;
  bool json_summary = false, extrapolate = false;
  FlagThresholds thresholds;
  double dip_tol_deg = rad_to_deg(FlagThresholds{}.dip_tol_rad);
  double field_norm = 0.0, dip_deg = 0.0, gravity = 0.0;
  int decimals = 6;
  int threads = 2;
  std::size_t max_messages = 20;
  CLI::Option *declination_opt = nullptr, *lat_opt = nullptr, *lon_opt = nullptr, *date_opt = nullptr,
              *model_opt = nullptr, *height_opt = nullptr, *field_norm_opt = nullptr, *dip_opt = nullptr,
              *gravity_opt = nullptr;
};

constexpr std::array<std::string_view, 9> kOutputColumns = {
    "roll_deg",         "pitch_deg",       "magnetic_heading_deg",
    "true_heading_deg", "declination_deg", "horizontal_field",
    "field_norm",       "dip_deg",         "flags"};
constexpr std::array<std::string_view, 13> kRoles = {
    "t_s", "mx", "my", "mz", "ax", "ay", "az", "roll_deg", "pitch_deg", "lat_deg", "lon_deg", "height_km", "date"};

/// Checks the ranges of the numeric options, naming the option ("--norm-tol must be a finite number > 0 (got
/// -1)"), before the pipeline's own checks (which name its settings) can see them. Throws InputError.
void check_heading_options(const HeadingOptions& o);

/// Registers the `heading` subcommand and its options (the callback is the caller's).
CLI::App* add_heading_options(CLI::App& app, HeadingOptions& o);

struct Summary {
  std::size_t rows = 0;
  HeadingStatistics stats;
};

/// The --json-summary object.
nlohmann::json summary_json(const Summary& s, std::size_t bad_rows, const HeadingOptions& o, const std::string& input,
                            const HeadingPipeline& p, const ReferencePolicy& refs);

}  // namespace maghead::cli
