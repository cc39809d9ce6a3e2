// `maghead grid`: the geomagnetic elements of `field` (field_elements.hpp) on a latitude/longitude grid, computed
// on all cores and written in order in constant memory.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <memory>
#include <mutex>
#include <ostream>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "commands.hpp"
#include "field_elements.hpp"
#include "maghead/conventions.hpp"
#include "maghead/csv.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "maghead/geomag/elements.hpp"
#include "maghead/geomag/model.hpp"
#include "output.hpp"

namespace maghead::cli {

namespace {

std::string join_csv(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + v[i];
  return s;
}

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

void register_grid_command(CLI::App& app, Context& ctx) {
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
