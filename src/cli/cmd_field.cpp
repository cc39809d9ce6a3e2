// `maghead field` (one point, or a CSV of points) and `maghead grid` (a latitude/longitude grid on all cores):
// the geomagnetic elements, their annual rates, uncertainty and zone from a built-in or user-supplied model.
#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <fstream>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <ostream>
#include <string>
#include <thread>
#include <vector>

#include "commands.hpp"
#include "csv_writer.hpp"
#include "io.hpp"
#include "log_input.hpp"
#include "maghead/conventions.hpp"
#include "maghead/csv.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "maghead/geomag/elements.hpp"
#include "maghead/geomag/model.hpp"
#include "output.hpp"

namespace maghead::cli {

namespace {

using geomag::FieldPoint;

// The element columns of the CSV outputs and the JSON keys, in output order (GV is optional, handled apart).
struct ElementColumn {
  const char* key;
  double FieldPoint::*member;
};
constexpr ElementColumn kMainElements[] = {{"X_nT", &FieldPoint::X_nT},  {"Y_nT", &FieldPoint::Y_nT},
                                           {"Z_nT", &FieldPoint::Z_nT},  {"H_nT", &FieldPoint::H_nT},
                                           {"F_nT", &FieldPoint::F_nT},  {"I_deg", &FieldPoint::I_deg},
                                           {"D_deg", &FieldPoint::D_deg}};
constexpr ElementColumn kRates[] = {
    {"Xdot_nT_per_yr", &FieldPoint::Xdot_nT_per_yr},  {"Ydot_nT_per_yr", &FieldPoint::Ydot_nT_per_yr},
    {"Zdot_nT_per_yr", &FieldPoint::Zdot_nT_per_yr},  {"Hdot_nT_per_yr", &FieldPoint::Hdot_nT_per_yr},
    {"Fdot_nT_per_yr", &FieldPoint::Fdot_nT_per_yr},  {"Idot_deg_per_yr", &FieldPoint::Idot_deg_per_yr},
    {"Ddot_deg_per_yr", &FieldPoint::Ddot_deg_per_yr}};
constexpr const char* kGvKey = "GV_deg";
constexpr const char* kZoneKey = "zone";

// All element columns: X..D, GV, rates, zone.
std::vector<std::string> all_element_keys() {
  std::vector<std::string> k;
  for (const auto& c : kMainElements) k.emplace_back(c.key);
  k.emplace_back(kGvKey);
  for (const auto& c : kRates) k.emplace_back(c.key);
  k.emplace_back(kZoneKey);
  return k;
}

// The CSV text of one element column (empty GV outside |lat| >= 55 deg).
std::string element_text(const FieldPoint& p, const std::string& key) {
  if (key == kGvKey) return p.GV_deg ? round_trip(*p.GV_deg) : std::string();
  if (key == kZoneKey) return geomag::zone_name(p.zone);
  for (const auto& c : kMainElements)
    if (key == c.key) return round_trip(p.*c.member);
  for (const auto& c : kRates)
    if (key == c.key) return round_trip(p.*c.member);
  throw InputError("unknown element '" + key + "'");
}

// "--element D" accepts the JSON key ("D_deg") or its short name ("D", "Ddot", "GV", "zone").
std::string element_key(const std::string& name) {
  for (const std::string& k : all_element_keys())
    if (name == k || name == k.substr(0, k.find('_'))) return k;
  std::string keys;
  for (const std::string& k : all_element_keys()) keys += (keys.empty() ? "" : ", ") + k;
  throw InputError("--element: unknown element '" + name + "' (one of " + keys + ")");
}

std::string join_csv(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + v[i];
  return s;
}

// Today's date (UTC) as a decimal year, the default of --date.
double today_decimal_year() {
  const auto days = std::chrono::floor<std::chrono::days>(std::chrono::system_clock::now());
  const std::chrono::year_month_day ymd{days};
  return geomag::parse_date(
      fmt::format("{:04d}-{:02d}-{:02d}", int(ymd.year()), unsigned(ymd.month()), unsigned(ymd.day())), "today");
}

struct ZoneCount {
  std::size_t caution = 0, blackout = 0;
  std::string first_where;
  void add(geomag::Zone z, const std::string& where) {
    if (z == geomag::Zone::ok) return;
    (z == geomag::Zone::caution ? caution : blackout)++;
    if (first_where.empty()) first_where = where;
  }
  void warn(std::ostream& err) const {
    if (caution + blackout == 0) return;
    err << fmt::format(
        "maghead: warning: {} point(s) in the blackout zone (H <= {} nT) and {} in the caution zone (H <= {} nT), "
        "first at {}: the declination is unreliable there\n",
        blackout, geomag::kBlackoutH_nT, caution, geomag::kCautionH_nT, first_where);
  }
};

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
  CLI::Option* date_opt = nullptr;  // given at all: --date "" is an error, not today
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
// rows; they are reported and make the command exit 2 at the end.
int run_batch(Context& ctx, const FieldOptions& o) {
  if (o.lat_deg || o.lon_deg || o.date_opt->count())
    throw InputError("field: --input takes the position and date from its columns: drop --lat/--lon/--date");
  if (o.json) throw InputError("field: --json is for one point; --input writes CSV");
  refuse_same_file(o.input, o.output);
  const auto model = geomag::resolve_model(o.model);
  LogInput in(o.input, o.columns, kBatchRoles);
  const std::size_t c_date = in.require("date"), c_lat = in.require("lat_deg"), c_lon = in.require("lon_deg"),
                    c_h = in.require("height_km");
  Output output(o.output, ctx.out);
  CsvWriter out(output.stream(), output.name(), in.live());
  const std::vector<std::string> keys = all_element_keys();
  std::vector<std::string> header = in.header();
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
    double lat = 0, lon = 0, h = 0;
    if (!in.complete()) {
      reason = in.problem();
    } else if (in.number(c_lat, "lat_deg", lat, reason) && in.number(c_lon, "lon_deg", lon, reason) &&
               in.number(c_h, "height_km", h, reason)) {
      try {
        p = geomag::lookup(model, lat, lon, h, in.field(c_date), o.extrapolate, where).point;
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

// ---- maghead grid ----

struct Range {
  double from = 0, to = 0, step = 0;
  std::size_t count = 0;
  int decimals = -1;  // of A and STEP as written (the coordinates are rounded to them); -1: not rounded
  double at(std::size_t i) const {
    const double v = from + double(i) * step;
    if (decimals < 0) return v;
    // from + i * step carries float noise (0.1 * 3 = 0.30000000000000004): rounded to the decimals of the input,
    // k / 10^d with k an exact integer is the double nearest to the decimal value, which prints as written (0.3).
    const double scale = kPow10[decimals];
    return std::round(v * scale) / scale;
  }
  static constexpr double kPow10[] = {1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12};
};

// Digits after the decimal point of a plain decimal ("0.25" -> 2, "10" -> 0); -1 for an exponent form.
int decimals_of(std::string_view text) {
  if (text.find_first_of("eE") != std::string_view::npos) return -1;
  const auto dot = text.find('.');
  if (dot == std::string_view::npos) return 0;
  std::size_t n = 0;
  for (std::size_t i = dot + 1; i < text.size() && text[i] >= '0' && text[i] <= '9'; ++i) ++n;
  return static_cast<int>(n);
}

Range parse_range(const std::string& text, const char* option) {
  const auto c1 = text.find(':'), c2 = text.find(':', c1 == std::string::npos ? c1 : c1 + 1);
  Range r;
  if (c1 == std::string::npos || c2 == std::string::npos ||
      parse_number(std::string_view(text).substr(0, c1), r.from) != NumberStatus::ok ||
      parse_number(std::string_view(text).substr(c1 + 1, c2 - c1 - 1), r.to) != NumberStatus::ok ||
      parse_number(std::string_view(text).substr(c2 + 1), r.step) != NumberStatus::ok)
    throw InputError(fmt::format("{}: '{}' is not A:B:STEP (degrees)", option, excerpt(text)));
  if (!(r.step > 0) || r.to < r.from)
    throw InputError(fmt::format("{}: '{}' needs STEP > 0 and A <= B", option, excerpt(text)));
  constexpr double kEndSlack = 1e-9;  // B is included when it is a whole number of steps from A up to rounding
  const double n = std::floor((r.to - r.from) / r.step + kEndSlack);
  constexpr double kMaxPerAxis = 1e6;
  if (n >= kMaxPerAxis) throw InputError(fmt::format("{}: '{}' gives more than 1e6 values", option, excerpt(text)));
  r.count = static_cast<std::size_t>(n) + 1;
  const int d =
      std::max(decimals_of(std::string_view(text).substr(0, c1)), decimals_of(std::string_view(text).substr(c2 + 1)));
  const bool plain =
      decimals_of(std::string_view(text).substr(0, c1)) >= 0 && decimals_of(std::string_view(text).substr(c2 + 1)) >= 0;
  // Rounding is exact while |value| * 10^d stays below 2^53 (coordinates are at most a few hundred degrees).
  if (plain && d <= 12 && std::max(std::abs(r.from), std::abs(r.to)) * Range::kPow10[d] < 4e15) r.decimals = d;
  return r;
}

struct GridOptions {
  std::string lat_range, lon_range, date, model{geomag::kDefaultModel}, element;
  double height_km = 0.0;
  bool extrapolate = false;
  CLI::Option* date_opt = nullptr;
};

// The grid is cut into tiles of at most kTileLongitudes points of one latitude row, computed by a pool of workers
// and written in order by the calling thread. At most kTilesInFlight(threads) tiles exist at once, so memory is
// bounded by a constant (a few MB) whatever the width or height of the grid; writing overlaps computing.
constexpr std::size_t kTileLongitudes = 2048;

struct GridTile {
  std::string text;
  ZoneCount zones;
  bool ready = false;
};

int run_grid(Context& ctx, const GridOptions& o) {
  const Range lat = parse_range(o.lat_range, "--lat-range"), lon = parse_range(o.lon_range, "--lon-range");
  const auto model = geomag::resolve_model(o.model);
  const double year = o.date_opt && o.date_opt->count() ? geomag::parse_date(o.date, "--date") : today_decimal_year();
  geomag::check_query(*model, lat.from, lon.from, o.height_km, year, o.extrapolate, "grid");
  geomag::check_query(*model, lat.at(lat.count - 1), lon.at(lon.count - 1), o.height_km, year, o.extrapolate, "grid");
  const std::vector<std::string> keys =
      o.element.empty() ? all_element_keys() : std::vector<std::string>{element_key(o.element)};
  ctx.out << "lat_deg,lon_deg," << join_csv(keys) << '\n';

  const std::size_t tiles_per_row = (lon.count + kTileLongitudes - 1) / kTileLongitudes;
  const std::size_t n_tiles = lat.count * tiles_per_row;
  const std::size_t n_workers = std::max(1u, std::thread::hardware_concurrency());
  const std::size_t window = 2 * n_workers;  // tiles in flight: each worker has one to fill while one waits
  std::vector<GridTile> slots(window);
  std::mutex mutex;
  std::condition_variable changed;
  std::size_t next = 0, written = 0;
  bool stop = false;
  std::exception_ptr failure;

  const auto compute = [&](std::size_t t, GridTile& tile) {
    const std::size_t row = t / tiles_per_row, first = (t % tiles_per_row) * kTileLongitudes;
    const std::size_t last = std::min(lon.count, first + kTileLongitudes);
    const double lat_deg = lat.at(row);
    const std::string lat_text = round_trip(lat_deg);
    const geomag::LatitudeCircle circle = model->circle(deg_to_rad(lat_deg), o.height_km, year);
    tile.text.clear();
    tile.zones = {};
    for (std::size_t k = first; k < last; ++k) {
      const double lon_deg = lon.at(k);
      const FieldPoint p = geomag::to_elements(circle.at(deg_to_rad(lon_deg)), lat_deg, lon_deg, model->error_model());
      if (p.zone != geomag::Zone::ok)  // the place is formatted for the first such point only
        tile.zones.add(p.zone, tile.zones.first_where.empty()
                                   ? fmt::format("lat {} deg, lon {} deg", lat_text, round_trip(lon_deg))
                                   : std::string());
      tile.text += lat_text;
      tile.text += ',';
      tile.text += round_trip(lon_deg);
      for (const std::string& key : keys) {
        tile.text += ',';
        tile.text += element_text(p, key);
      }
      tile.text += '\n';
    }
  };
  const auto work = [&] {
    std::unique_lock<std::mutex> lock(mutex);
    while (true) {
      changed.wait(lock, [&] { return stop || next >= n_tiles || next < written + window; });
      if (stop || next >= n_tiles) return;
      const std::size_t t = next++;
      GridTile& tile = slots[t % window];
      lock.unlock();
      try {
        compute(t, tile);
      } catch (...) {
        lock.lock();
        if (!failure) failure = std::current_exception();
        stop = true;
        changed.notify_all();
        return;
      }
      lock.lock();
      tile.ready = true;
      changed.notify_all();
    }
  };
  std::vector<std::thread> pool;
  for (std::size_t i = 0; i < std::min(n_workers, n_tiles); ++i) pool.emplace_back(work);
  ZoneCount zones;
  try {
    for (std::size_t t = 0; t < n_tiles; ++t) {
      GridTile& tile = slots[t % window];
      {
        std::unique_lock<std::mutex> lock(mutex);
        changed.wait(lock, [&] { return stop || tile.ready; });
        if (stop) break;
      }
      ctx.out.write(tile.text.data(), static_cast<std::streamsize>(tile.text.size()));
      zones.caution += tile.zones.caution;
      zones.blackout += tile.zones.blackout;
      if (zones.first_where.empty()) zones.first_where = tile.zones.first_where;
      const std::lock_guard<std::mutex> lock(mutex);
      tile.ready = false;
      ++written;
      changed.notify_all();
    }
  } catch (...) {
    {
      const std::lock_guard<std::mutex> lock(mutex);
      stop = true;
      changed.notify_all();
    }
    for (auto& th : pool) th.join();
    throw;
  }
  {
    const std::lock_guard<std::mutex> lock(mutex);
    stop = true;
    changed.notify_all();
  }
  for (auto& th : pool) th.join();
  if (failure) std::rethrow_exception(failure);
  zones.warn(ctx.err);
  return kExitOk;
}

}  // namespace

void register_field_commands(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<FieldOptions>();
  CLI::App* f = app.add_subcommand("field", "Geomagnetic field, rates, uncertainty and zone at a point or for a CSV");
  f->add_option("--lat", o->lat_deg, "Geodetic latitude, deg (WGS84), -90 to 90");
  f->add_option("--lon", o->lon_deg, "Longitude, deg, positive east");
  f->add_option("--height-km", o->height_km, "Height above the WGS84 ellipsoid, km (default 0; -10 to 1000)");
  o->date_opt =
      f->add_option("--date", o->date, "Decimal year (2025.5), YYYY-MM-DD or an ISO date-time (default: today, UTC)");
  f->add_option("--geomag-model,--model", o->model,
                "wmm2025 (default), wmmhr2025, igrf14, or a .COF / igrfNNcoeffs.txt file");
  f->add_option("--input", o->input,
                "CSV ('-': standard input) with columns date,lat_deg,lon_deg,height_km (others passed through)");
  f->add_option("--output", o->output, "Output CSV for --input (default or '-': standard output)");
  f->add_option("--columns", o->columns, "Column names for --input: canonical=Header Name,...");
  f->add_flag("--json", o->json, "Print one JSON object");
  f->add_flag("--extrapolate", o->extrapolate, "Evaluate outside the model's validity");
  f->callback([&ctx, o] { ctx.exit_code = o->input.empty() ? run_point(ctx, *o) : run_batch(ctx, *o); });

  auto g = std::make_shared<GridOptions>();
  CLI::App* gr = app.add_subcommand("grid", "Geomagnetic elements on a latitude/longitude grid (CSV, all cores)");
  gr->add_option("--lat-range", g->lat_range, "A:B:STEP latitudes, deg (B included)")->required();
  gr->add_option("--lon-range", g->lon_range, "A:B:STEP longitudes, deg (B included)")->required();
  gr->add_option("--height-km", g->height_km, "Height above the WGS84 ellipsoid, km (default 0)");
  g->date_opt = gr->add_option("--date", g->date, "Decimal year, YYYY-MM-DD or an ISO date-time (default: today, UTC)");
  gr->add_option("--geomag-model,--model", g->model, "wmm2025 (default), wmmhr2025, igrf14, or a coefficient file");
  gr->add_option("--element", g->element, "One element only (D, I, F, H, X, Y, Z, GV, Ddot, ... or a JSON key)");
  gr->add_flag("--extrapolate", g->extrapolate, "Evaluate outside the model's validity");
  gr->callback([&ctx, g] { ctx.exit_code = run_grid(ctx, *g); });
}

}  // namespace maghead::cli
