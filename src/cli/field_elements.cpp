// The geomagnetic element columns of `field` and `grid` (field_elements.hpp).
#include "field_elements.hpp"

#include <fmt/format.h>

#include <chrono>
#include <ostream>

#include "maghead/error.hpp"
#include "maghead/geomag/elements.hpp"
#include "output.hpp"

namespace maghead::cli {

std::vector<std::string> all_element_keys() {
  std::vector<std::string> k;
  for (const auto& c : kMainElements) k.emplace_back(c.key);
  k.emplace_back(kGvKey);
  for (const auto& c : kRates) k.emplace_back(c.key);
  k.emplace_back(kZoneKey);
  return k;
}

std::string element_text(const FieldPoint& p, const std::string& key) {
  if (key == kGvKey) return p.GV_deg ? round_trip(*p.GV_deg) : std::string();
  if (key == kZoneKey) return geomag::zone_name(p.zone);
  for (const auto& c : kMainElements)
    if (key == c.key) return round_trip(p.*c.member);
  for (const auto& c : kRates)
    if (key == c.key) return round_trip(p.*c.member);
  for (const auto& c : kUncertainty)
    if (key == c.key) return p.uncertainty.available ? round_trip(p.uncertainty.*c.member) : std::string();
  throw InputError("unknown element '" + key + "'");
}

std::string element_key(const std::string& name) {
  for (const std::string& k : all_element_keys())
    if (name == k || name == k.substr(0, k.find('_'))) return k;
  std::string keys;
  for (const std::string& k : all_element_keys()) keys += (keys.empty() ? "" : ", ") + k;
  throw InputError("--element: unknown element '" + name + "' (one of " + keys + ")");
}

double today_decimal_year() {
  const auto days = std::chrono::floor<std::chrono::days>(std::chrono::system_clock::now());
  const std::chrono::year_month_day ymd{days};
  return geomag::parse_date(
      fmt::format("{:04d}-{:02d}-{:02d}", int(ymd.year()), unsigned(ymd.month()), unsigned(ymd.day())), "today");
}

void ZoneCount::add(geomag::Zone z, const std::string& where) {
  if (z == geomag::Zone::ok) return;
  (z == geomag::Zone::caution ? caution : blackout)++;
  if (first_where.empty()) first_where = where;
}

void ZoneCount::warn(std::ostream& err) const {
  if (caution + blackout == 0) return;
  err << fmt::format(
      "maghead: warning: {} point(s) in the blackout zone (H <= {} nT) and {} in the caution zone (H <= {} nT), "
      "first at {}: the declination is unreliable there\n",
      blackout, geomag::kBlackoutH_nT, caution, geomag::kCautionH_nT, first_where);
}

}  // namespace maghead::cli
