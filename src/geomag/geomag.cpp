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

double days_in_year(int y) { return is_leap(y) ? 366.0 : 365.0; }

bool digits_at(std::string_view s, std::size_t b, std::size_t n) {
  if (b + n > s.size()) return false;
  for (std::size_t i = b; i < b + n; ++i)
    if (!std::isdigit(static_cast<unsigned char>(s[i]))) return false;
  return true;
}

int number_at(std::string_view s, std::size_t b, std::size_t n) {
  int v = 0;
  for (std::size_t i = b; i < b + n; ++i) v = v * 10 + (s[i] - '0');
  return v;
}

// ISO 8601 "YYYY-MM-DD", optionally followed by a time "THH:MM[:SS[.fff]]" (T, t or a space) and a zone "Z",
// "+HH:MM", "+HHMM" or "+HH" (a time without a zone is UTC) -> decimal year of the UTC instant,
// year + (day_of_year - 1 + seconds_of_day / 86400) / days_in_year (NOAA's convention, the time of day added).
// nullopt if the text does not start like a date; throws for an impossible date or a malformed time.
std::optional<double> parse_iso_date(std::string_view s, const std::string& where) {
  if (s.size() < 10 || s[4] != '-' || s[7] != '-' || !digits_at(s, 0, 4) || !digits_at(s, 5, 2) || !digits_at(s, 8, 2))
    return std::nullopt;
  const auto bad = [&](const std::string& why) {
    return InputError(fmt::format("{}: date '{}' {}", where, excerpt(s), why));
  };
  int y = number_at(s, 0, 4);
  const int mo = number_at(s, 5, 2), d = number_at(s, 8, 2);
  static constexpr int kDays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (mo < 1 || mo > 12) throw bad(fmt::format("has month {} (expected 1 to 12)", mo));
  const int dim = kDays[mo - 1] + (mo == 2 && is_leap(y) ? 1 : 0);
  if (d < 1 || d > dim) throw bad(fmt::format("has day {} (month {} has {} days)", d, mo, dim));
  int doy = d;
  for (int k = 1; k < mo; ++k) doy += kDays[k - 1] + (k == 2 && is_leap(y) ? 1 : 0);
  double seconds = 0.0;  // of the day, UTC
  std::size_t i = 10;
  if (i < s.size()) {
    constexpr const char* kShape = "is not YYYY-MM-DD[THH:MM[:SS[.fff]][Z|+HH:MM]]";
    if (!(s[i] == 'T' || s[i] == 't' || s[i] == ' ')) throw bad(kShape);
    ++i;
    if (!digits_at(s, i, 2) || i + 2 >= s.size() || s[i + 2] != ':' || !digits_at(s, i + 3, 2)) throw bad(kShape);
    const int hh = number_at(s, i, 2), mm = number_at(s, i + 3, 2);
    i += 5;
    double ss = 0.0;
    if (i < s.size() && s[i] == ':') {
      if (!digits_at(s, i + 1, 2)) throw bad(kShape);
      ss = number_at(s, i + 1, 2);
      i += 3;
      if (i < s.size() && (s[i] == '.' || s[i] == ',')) {
        ++i;
        double scale = 0.1;
        const std::size_t b = i;
        for (; i < s.size() && std::isdigit(static_cast<unsigned char>(s[i])); ++i, scale /= 10)
          ss += (s[i] - '0') * scale;
        if (i == b) throw bad(kShape);
      }
    }
    if (hh > 23 || mm > 59 || ss >= 61.0)
      throw bad(fmt::format("has the time {:02}:{:02}:{:02} (out of range)", hh, mm, ss));
    seconds = hh * 3600.0 + mm * 60.0 + ss;
    if (i < s.size()) {
      if (s[i] == 'Z' || s[i] == 'z') {
        ++i;
      } else if (s[i] == '+' || s[i] == '-') {
        const double sign = s[i] == '+' ? 1.0 : -1.0;
        ++i;
        if (!digits_at(s, i, 2)) throw bad(kShape);
        const int oh = number_at(s, i, 2);
        int om = 0;
        i += 2;
        if (i < s.size() && s[i] == ':') ++i;
        if (i < s.size()) {
          if (!digits_at(s, i, 2)) throw bad(kShape);
          om = number_at(s, i, 2);
          i += 2;
        }
        if (oh > 23 || om > 59) throw bad("has a zone offset out of range");
        seconds -= sign * (oh * 3600.0 + om * 60.0);  // local time = UTC + offset
      } else {
        throw bad(kShape);
      }
    }
    if (i != s.size()) throw bad(kShape);
  }
  double days = (doy - 1) + seconds / 86400.0;  // since the start of year y, UTC; may leave the year by the offset
  if (days < 0.0) {
    --y;
    days += days_in_year(y);
  } else if (days >= days_in_year(y)) {
    days -= days_in_year(y);
    ++y;
  }
  return y + days / days_in_year(y);
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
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
  if (name_or_path.empty()) throw InputError("model '': empty name (built-in models: wmm2025, wmmhr2025, igrf14)");
  if (auto m = builtin_model(lower(name_or_path))) return m;  // built-in names in any case: WMM2025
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
  if (s.empty())
    throw InputError(fmt::format("{}: the date is empty (give a decimal year, e.g. 2025.5, or YYYY-MM-DD)", where));
  double v = 0;
  if (auto iso = parse_iso_date(s, where)) {
    v = *iso;
  } else if (parse_number(s, v) != NumberStatus::ok) {
    throw InputError(fmt::format(
        "{}: date '{}' is neither a decimal year (e.g. 2025.5) nor an ISO date (YYYY-MM-DD, 2026-06-21T10:00:00Z)",
        where, excerpt(text)));
  }
  if (!(v >= kMinDecimalYear && v <= kMaxDecimalYear))
    throw InputError(fmt::format("{}: date '{}' outside the supported dates ({:g} to {:g}, also with --extrapolate)",
                                 where, excerpt(text), kMinDecimalYear, kMaxDecimalYear));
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
  if (!(decimal_year >= kMinDecimalYear && decimal_year <= kMaxDecimalYear))
    throw InputError(fmt::format("{}: date {} outside the supported dates ({:g} to {:g}, also with --extrapolate)",
                                 where, decimal_year, kMinDecimalYear, kMaxDecimalYear));
  if (!extrapolate && !(decimal_year >= m.valid_from_yr() && decimal_year <= m.valid_to_yr())) {
    // A built-in model that covers the date is better advice than extrapolating this one.
    std::string covered;
    for (const auto& name : builtin_names()) {
      const auto other = builtin_model(name);
      if (!other || lower(other->name()) == lower(m.name()) || name == lower(m.name())) continue;
      if (decimal_year >= other->valid_from_yr() && decimal_year <= other->valid_to_yr())
        covered += fmt::format("the built-in {} covers it ({:.1f} to {:.1f}: --model {}); ", name,
                               other->valid_from_yr(), other->valid_to_yr(), name);
    }
    throw OutsideValidity(
        fmt::format("{}: date {:.4f} outside the validity of {} ({:.1f} to {:.1f}); {}extrapolation "
                    "not allowed",
                    where, decimal_year, m.name(), m.valid_from_yr(), m.valid_to_yr(), covered));
  }
}

FieldPoint evaluate(const Model& m, double lat_deg, double lon_deg, double height_km, double decimal_year) {
  const NedFieldRate f = m.field(deg_to_rad(lat_deg), deg_to_rad(lon_deg), height_km, decimal_year);
  return to_elements(f, lat_deg, lon_deg, m.error_model());
}

std::string model_name(const Model& m) { return m.name(); }
double valid_from(const Model& m) { return m.valid_from_yr(); }
double valid_to(const Model& m) { return m.valid_to_yr(); }

}  // namespace maghead::geomag
