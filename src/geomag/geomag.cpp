// The stable entry point (maghead/geomag.hpp): model lookup, dates, query checks, evaluation.
#include "maghead/geomag.hpp"

#include <fmt/format.h>

#include <cctype>
#include <cmath>
#include <filesystem>

#include "builtin.hpp"
#include "maghead/conventions.hpp"
#include "maghead/csv.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag/elements.hpp"
#include "maghead/geomag/model.hpp"
#include "maghead/geomag/readers.hpp"

namespace maghead::geomag {

namespace {

constexpr double kMinHeight_km = -10.0;
constexpr double kMaxHeight_km = 1000.0;

bool is_leap(int y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }

// "YYYY-MM-DD" -> decimal year; nullopt if the text does not have that shape; throws for an impossible date.
std::optional<double> parse_iso_date(std::string_view s, const std::string& where) {
  if (s.size() != 10 || s[4] != '-' || s[7] != '-') return std::nullopt;
  for (std::size_t i : {0, 1, 2, 3, 5, 6, 8, 9})
    if (!std::isdigit(static_cast<unsigned char>(s[i]))) return std::nullopt;
  auto num = [&](std::size_t b, std::size_t n) {
    int v = 0;
    for (std::size_t i = b; i < b + n; ++i) v = v * 10 + (s[i] - '0');
    return v;
  };
  const int y = num(0, 4), mo = num(5, 2), d = num(8, 2);
  static constexpr int kDays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (mo < 1 || mo > 12) throw InputError(fmt::format("{}: date '{}' has month {} (expected 1 to 12)", where, s, mo));
  const int dim = kDays[mo - 1] + (mo == 2 && is_leap(y) ? 1 : 0);
  if (d < 1 || d > dim)
    throw InputError(fmt::format("{}: date '{}' has day {} (month {} has {} days)", where, s, d, mo, dim));
  int doy = d;
  for (int k = 1; k < mo; ++k) doy += kDays[k - 1] + (k == 2 && is_leap(y) ? 1 : 0);
  const double days_in_year = is_leap(y) ? 366.0 : 365.0;
  return y + (doy - 1) / days_in_year;
}

}  // namespace

const char* zone_name(Zone z) noexcept {
  switch (z) {
    case Zone::caution:
      return "caution";
    case Zone::blackout:
      return "blackout";
    case Zone::ok:
      break;
  }
  return "ok";
}

std::shared_ptr<const Model> resolve_model(const std::string& name_or_path) {
  if (auto m = builtin_model(name_or_path)) return m;
  std::error_code ec;
  if (!std::filesystem::exists(name_or_path, ec)) {
    std::string names;
    for (const auto& n : builtin_names()) names += (names.empty() ? "" : ", ") + n;
    throw InputError(
        fmt::format("model '{}': not a built-in model ({}) nor a readable coefficient file", name_or_path, names));
  }
  return std::make_shared<const Model>(read_model_file(name_or_path));
}

double parse_date(std::string_view text, const std::string& where) {
  std::string_view s = text;
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  if (auto iso = parse_iso_date(s, where)) return *iso;
  double v = 0;
  if (parse_number(s, v) != NumberStatus::ok)
    throw InputError(
        fmt::format("{}: date '{}' is neither a decimal year (e.g. 2025.5) nor a YYYY-MM-DD date", where, text));
  return v;
}

void check_query(const Model& m, double lat_deg, double lon_deg, double height_km, double decimal_year,
                 bool extrapolate, const std::string& where) {
  if (!(lat_deg >= -90.0 && lat_deg <= 90.0))
    throw InputError(fmt::format("{}: latitude {} deg outside [-90, 90]", where, lat_deg));
  if (!std::isfinite(lon_deg)) throw InputError(fmt::format("{}: longitude {} deg is not finite", where, lon_deg));
  if (!(height_km >= kMinHeight_km && height_km <= kMaxHeight_km))
    throw InputError(
        fmt::format("{}: height {} km outside [{}, {}] km", where, height_km, kMinHeight_km, kMaxHeight_km));
  if (!std::isfinite(decimal_year)) throw InputError(fmt::format("{}: date {} is not finite", where, decimal_year));
  if (!extrapolate && !(decimal_year >= m.valid_from_yr() && decimal_year <= m.valid_to_yr()))
    throw OutsideValidity(
        fmt::format("{}: date {} outside the validity of {} ({:.1f} to {:.1f}); extrapolation not allowed", where,
                    decimal_year, m.name(), m.valid_from_yr(), m.valid_to_yr()));
}

FieldPoint evaluate(const Model& m, double lat_deg, double lon_deg, double height_km, double decimal_year) {
  const NedFieldRate f = m.field(deg_to_rad(lat_deg), deg_to_rad(lon_deg), height_km, decimal_year);
  return to_elements(f, lat_deg, lon_deg, m.error_model());
}

std::string model_name(const Model& m) { return m.name(); }
double valid_from(const Model& m) { return m.valid_from_yr(); }
double valid_to(const Model& m) { return m.valid_to_yr(); }

}  // namespace maghead::geomag
