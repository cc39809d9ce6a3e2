// `maghead field`: the geomagnetic elements, their annual rates, uncertainty and zone from a built-in or
// user-supplied model, at one point or for a CSV of points (`grid`, the same elements on a grid: cmd_grid.cpp).
#include <fmt/format.h>

#include <limits>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "commands.hpp"
#include "csv_writer.hpp"
#include "field_elements.hpp"
#include "io.hpp"
#include "log_input.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "output.hpp"

namespace maghead::cli {

namespace {

void warn_zone(std::ostream& err, const FieldPoint& p) {
  if (p.zone == geomag::Zone::ok) return;
  err << fmt::format("maghead: warning: H = {:.0f} nT: {} zone of the WMM ({}): the declination is unreliable\n",
                     p.H_nT, geomag::zone_name(p.zone),
                     p.zone == geomag::Zone::blackout ? "H <= 2000 nT" : "2000 < H <= 6000 nT");
}

// ---- maghead field: one point ----

struct FieldOptions {
  std::optional<double> lat_deg, lon_deg;
  double height_km = 0.0;
  std::string date, model{geomag::kDefaultModel}, input, output, columns;
  bool json = false, extrapolate = false;
  CLI::Option* date_opt = nullptr;    // given at all: --date "" is an error, not today
  CLI::Option* height_opt = nullptr;  // given at all (refused with a height_km column)
};

nlohmann::json point_json(const geomag::Model& m, double year, double lat, double lon, double h, const FieldPoint& p) {
  nlohmann::json j;
  j["model"] = geomag::model_name(m);
  j["date_decimal_year"] = year;
  j["lat_deg"] = lat;
  j["lon_deg"] = lon;
  j["height_km"] = h;
  for (const auto& c : kMainElements) j[c.key] = p.*c.member;
  j[kGvKey] = p.GV_deg ? nlohmann::json(*p.GV_deg) : nlohmann::json(nullptr);
  for (const auto& c : kRates) j[c.key] = p.*c.member;
  if (p.uncertainty.available) {
    const auto& u = p.uncertainty;
    j["uncertainty"] = {{"X_nT", u.X_nT}, {"Y_nT", u.Y_nT},   {"Z_nT", u.Z_nT},  {"H_nT", u.H_nT},
                        {"F_nT", u.F_nT}, {"I_deg", u.I_deg}, {"D_deg", u.D_deg}};
  } else {
    j["uncertainty"] = nullptr;
  }
  j[kZoneKey] = geomag::zone_name(p.zone);
  return j;
}

void print_point(std::ostream& out, const geomag::Model& m, double year, double lat, double lon, double h,
                 const FieldPoint& p) {
  out << fmt::format("Model {} (valid {:.1f} to {:.1f}), date {} (decimal year)\n", geomag::model_name(m),
                     geomag::valid_from(m), geomag::valid_to(m), fixed(year, 4));
  out << fmt::format("Position: latitude {} deg, longitude {} deg, height {} km above the WGS84 ellipsoid\n\n",
                     round_trip(lat), round_trip(lon), round_trip(h));
  const auto& u = p.uncertainty;
  auto sigma = [&](double v, const char* unit, int dec) {
    return u.available ? fmt::format("{:>10} {}", fixed(v, dec), unit) : std::string("         -");
  };
  out << fmt::format("{:<34}{:>14}  {:<7}{:>12}  {:<10}{:>14}\n", "element", "value", "", "rate", "per year",
                     "1-sigma");
  auto row = [&](const char* name, double v, double rate, const char* unit, int dec, const std::string& sig) {
    out << fmt::format("{:<34}{:>14} {:<8}{:>12} {:<10} {}\n", name, fixed(v, dec), unit, fixed(rate, dec + 1),
                       std::string(unit) + "/yr", sig);
  };
  row("X  north component", p.X_nT, p.Xdot_nT_per_yr, "nT", 1, sigma(u.X_nT, "nT", 0));
  row("Y  east component", p.Y_nT, p.Ydot_nT_per_yr, "nT", 1, sigma(u.Y_nT, "nT", 0));
  row("Z  down component", p.Z_nT, p.Zdot_nT_per_yr, "nT", 1, sigma(u.Z_nT, "nT", 0));
  row("H  horizontal intensity", p.H_nT, p.Hdot_nT_per_yr, "nT", 1, sigma(u.H_nT, "nT", 0));
  row("F  total intensity", p.F_nT, p.Fdot_nT_per_yr, "nT", 1, sigma(u.F_nT, "nT", 0));
  row("I  inclination (dip, + down)", p.I_deg, p.Idot_deg_per_yr, "deg", 3, sigma(u.I_deg, "deg", 2));
  row("D  declination (+ east)", p.D_deg, p.Ddot_deg_per_yr, "deg", 3, sigma(u.D_deg, "deg", 2));
  out << fmt::format("{:<34}{:>14} {}\n", "GV grid variation", p.GV_deg ? fixed(*p.GV_deg, 3) : std::string("-"),
                     p.GV_deg ? "deg" : "(defined for |lat| >= 55 deg)");
  out << fmt::format("{:<34}{:>14}\n", "zone", geomag::zone_name(p.zone));
}

int run_point(Context& ctx, const FieldOptions& o) {
  if (!o.lat_deg || !o.lon_deg) throw InputError("field: give --lat and --lon, or --input FILE.csv");
  const auto model = geomag::resolve_model(o.model);
  const double year = o.date_opt->count() ? geomag::parse_date(o.date, "--date") : today_decimal_year();
  geomag::check_query(*model, *o.lat_deg, *o.lon_deg, o.height_km, year, o.extrapolate, "field");
  const FieldPoint p = geomag::evaluate(*model, *o.lat_deg, *o.lon_deg, o.height_km, year);
  warn_zone(ctx.err, p);
  if (o.json) {
    write_json(ctx.out, point_json(*model, year, *o.lat_deg, *o.lon_deg, o.height_km, p));
  } else {
    print_point(ctx.out, *model, year, *o.lat_deg, *o.lon_deg, o.height_km, p);
  }
  return kExitOk;
}

// ---- maghead field --input: a CSV of points ----

constexpr std::string_view kBatchRoles[] = {"date", "lat_deg", "lon_deg", "height_km"};

// Bad rows get an empty result row (the input's fields, empty elements), so that output rows line up with input
// rows; they are reported and make the command exit 2 at the end. --date and --height-km are the values of every
// row when the input has no such column (as in point mode: date today, height 0 when neither is given).
int run_batch(Context& ctx, const FieldOptions& o) {
  if (o.lat_deg || o.lon_deg) throw InputError("field: --input takes the positions from its columns: drop --lat/--lon");
  if (o.json) throw InputError("field: --json is for one point; --input writes CSV");
  refuse_same_file(o.input, o.output);
  const auto model = geomag::resolve_model(o.model);
  LogInput in(o.input, o.columns, kBatchRoles);
  const std::size_t c_lat = in.require("lat_deg"), c_lon = in.require("lon_deg");
  const std::optional<std::size_t> c_date = in.find("date"), c_h = in.find("height_km");
  if (c_date && o.date_opt->count())
    throw InputError(in.name() + ": has a date column: drop --date (it is the date of rows without one)");
  if (c_h && o.height_opt->count())
    throw InputError(in.name() + ": has a height_km column: drop --height-km (it is the height of rows without one)");
  std::string date_text;  // the date of every row without a date column, checked once here
  if (!c_date) {
    const bool given = o.date_opt->count() > 0;  // --date "" is an error, not today
    const double year = given ? geomag::parse_date(o.date, "--date") : today_decimal_year();
    geomag::check_query(*model, 0.0, 0.0, c_h ? 0.0 : o.height_km, year, o.extrapolate, "field");
    date_text = given ? o.date : round_trip(year);
  }
  Output output(o.output, ctx.out);
  CsvWriter out(output.stream(), output.name(), in.live());
  std::vector<std::string> keys = all_element_keys();
  for (const auto& c : kUncertainty) keys.insert(keys.end() - 1, c.key);  // before zone, as in --json
  // Every input column is passed through; one named as a result column (an earlier run's output read again) is
  // renamed input_<name>, as heading and ahrs do, so that the output's header stays unique.
  const std::vector<std::string_view> key_names(keys.begin(), keys.end());
  std::vector<std::string> header = in.passthrough({}, key_names).names;
  header.insert(header.end(), keys.begin(), keys.end());
  out.header(header);
  BadRows bad(ctx.err, in.name(), std::numeric_limits<std::size_t>::max(), "empty result row");
  ZoneCount zones;
  std::size_t rows = 0;
  std::string reason;
  while (in.next()) {
    ++rows;
    const std::string where = in.name() + ":" + std::to_string(in.line());
    std::optional<FieldPoint> p;
    double lat = 0, lon = 0, h = o.height_km;
    if (!in.complete()) {
      reason = in.problem();
    } else if (in.number(c_lat, "lat_deg", lat, reason) && in.number(c_lon, "lon_deg", lon, reason) &&
               (!c_h || in.number(*c_h, "height_km", h, reason))) {
      try {
        const std::string_view date = c_date ? in.field(*c_date) : std::string_view(date_text);
        p = geomag::lookup(model, lat, lon, h, date, o.extrapolate, where).point;
      } catch (const InputError& e) {
        reason = std::string(e.what()).substr(where.size() + 2);  // the message without its "FILE:LINE: "
      }
    }
    for (std::size_t i = 0; i < in.header().size(); ++i) {
      if (i) out.comma();
      if (i < in.size()) out.field(in.field(i));
    }
    if (p) {
      zones.add(p->zone, where);
      for (const std::string& k : keys) {
        out.comma();
        out.text() += element_text(*p, k);
      }
    } else {
      bad.add(in.line(), reason);
      out.text().append(keys.size(), ',');
    }
    out.end_row();
  }
  out.flush();
  output.finish();
  zones.warn(ctx.err);
  bad.finish(rows, "written as empty result rows");
  return bad.count() > 0 ? kExitBadInput : kExitOk;
}

}  // namespace

void register_field_command(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<FieldOptions>();
  CLI::App* f = app.add_subcommand("field", "Geomagnetic field, rates, uncertainty and zone at a point or for a CSV");
  f->add_option("--lat", o->lat_deg, "Geodetic latitude, deg (WGS84), -90 to 90");
  f->add_option("--lon", o->lon_deg, "Longitude, deg, positive east");
  o->height_opt = f->add_option("--height-km", o->height_km,
                                "Height above the WGS84 ellipsoid, km (default 0; -10 to 1000); with --input, of the "
                                "rows when it has no height_km column");
  o->date_opt = f->add_option("--date", o->date,
                              "Decimal year (2025.5), YYYY-MM-DD or an ISO date-time (default: today, UTC); with "
                              "--input, of the rows when it has no date column");
  f->add_option("--geomag-model,--model", o->model,
                "wmm2025 (default), wmmhr2025, igrf14, or a .COF / igrfNNcoeffs.txt file");
  f->add_option("--input", o->input,
                "CSV ('-': standard input) with columns lat_deg,lon_deg and date,height_km (or --date, --height-km); "
                "others passed through");
  f->add_option("--output", o->output, "Output CSV for --input (default or '-': standard output)");
  f->add_option("--columns", o->columns, "Column names for --input: canonical=Header Name,...");
  f->add_flag("--json", o->json, "Print one JSON object");
  f->add_flag("--extrapolate", o->extrapolate, "Evaluate outside the model's validity");
  f->callback([&ctx, o] { ctx.exit_code = o->input.empty() ? run_point(ctx, *o) : run_batch(ctx, *o); });
}

}  // namespace maghead::cli
