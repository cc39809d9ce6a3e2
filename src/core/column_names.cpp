// Column roles found by the names loggers give their columns (maghead/column_names.hpp).
#include "maghead/column_names.hpp"

#include <algorithm>
#include <array>
#include <cctype>

#include "maghead/error.hpp"

namespace maghead {

namespace {
std::string_view trim(std::string_view s) {
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  while (!s.empty() && s.back() == ' ') s.remove_suffix(1);
  return s;
}
}  // namespace

ColumnMap parse_column_map(std::string_view spec) {
  ColumnMap map;
  std::size_t start = 0;
  while (start <= spec.size()) {
    const std::size_t comma = spec.find(',', start);
    const std::string_view item = spec.substr(start, comma == std::string_view::npos ? spec.npos : comma - start);
    if (!trim(item).empty()) {
      const std::size_t eq = item.find('=');
      if (eq == std::string_view::npos)
        throw InputError("--columns: entry '" + std::string(item) + "' is not of the form name=Header Name");
      const std::string key(trim(item.substr(0, eq))), value(trim(item.substr(eq + 1)));
      if (key.empty() || value.empty())
        throw InputError("--columns: entry '" + std::string(item) + "' has an empty name");
      if (!map.emplace(key, value).second) throw InputError("--columns: '" + key + "' is mapped twice");
    }
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return map;
}

namespace {

// The words a unit suffix may be made of ("_rad_s", "_m_s2", "_uT"); a bracketed unit may be any text.
constexpr std::array<std::string_view, 17> kUnitWords = {
    "rad", "deg", "dps", "radps", "m", "s", "s2", "ms2", "mps2", "g", "ut", "nt", "mt", "mg", "gauss", "raw", "counts"};

struct Sensor {
  std::array<const char*, 3> roles;          // x, y, z
  std::array<std::string_view, 4> prefixes;  // the sensor's names ("" unused)
};
constexpr std::array<Sensor, 3> kSensors = {{{{"gx", "gy", "gz"}, {"gyr", "gyro", "gyroscope", ""}},
                                             {{"ax", "ay", "az"}, {"acc", "accel", "accelerometer", "acceleration"}},
                                             {{"mx", "my", "mz"}, {"mag", "magn", "magnetometer", ""}}}};
// Longer names are not looked at (a header field may be anything).
constexpr std::size_t kMaxRecognisedName = 64;

std::string lower(std::string_view s) {
  std::string r(s);
  std::transform(r.begin(), r.end(), r.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return r;
}

// "(...)" or "[...]" after optional spaces, the whole rest; its content in `inside`.
bool bracketed(std::string_view rest, std::string_view& inside) {
  rest = trim(rest);
  if (rest.size() < 2) return false;
  const char open = rest.front(), close = rest.back();
  if (!((open == '(' && close == ')') || (open == '[' && close == ']'))) return false;
  inside = trim(rest.substr(1, rest.size() - 2));
  return inside.find_first_of(")]") == std::string_view::npos;
}

// "" or "_word_word..." of unit words.
bool unit_suffix(std::string_view rest) {
  while (!rest.empty()) {
    if (rest.front() != '_') return false;
    rest.remove_prefix(1);
    const std::size_t end = std::min(rest.find('_'), rest.size());
    if (std::find(kUnitWords.begin(), kUnitWords.end(), rest.substr(0, end)) == kUnitWords.end()) return false;
    rest.remove_prefix(end);
  }
  return true;
}

// SENSOR[sep]AXIS[unit] for one of the sensor's prefixes (name lower-cased and trimmed).
bool sensor_axis(std::string_view name, const Sensor& sensor, char axis) {
  for (const std::string_view p : sensor.prefixes) {
    if (p.empty() || !name.starts_with(p)) continue;
    std::string_view rest = name.substr(p.size());
    if (!rest.empty() && std::string_view(" _.-").find(rest.front()) != std::string_view::npos) rest.remove_prefix(1);
    if (rest.empty() || rest.front() != axis) continue;
    rest.remove_prefix(1);
    std::string_view inside;
    if (trim(rest).empty() || bracketed(rest, inside) || unit_suffix(rest)) return true;
  }
  return false;
}

// t, time or timestamp in seconds: "_s" or "(s)" / "[s]".
bool time_in_seconds(std::string_view name) {
  for (const std::string_view p : {"timestamp", "time", "t"}) {
    if (!name.starts_with(p)) continue;
    const std::string_view rest = name.substr(p.size());
    std::string_view inside;
    if (rest == "_s" || (bracketed(rest, inside) && inside == "s")) return true;
  }
  return false;
}

}  // namespace

std::vector<RecognisedColumn> recognise_columns(const std::vector<std::string>& header, const ColumnMap& map,
                                                std::span<const std::string_view> roles) {
  const auto wanted = [&](std::string_view role) {
    if (std::find(roles.begin(), roles.end(), role) == roles.end()) return false;
    if (map.count(role)) return false;
    return std::find(header.begin(), header.end(), role) == header.end();
  };
  // Columns some role already reads: its mapped name, or its own name where it is not mapped.
  std::vector<std::string> taken;
  for (const auto& [role, name] : map) taken.push_back(name);
  for (const auto r : roles)
    if (!map.count(r)) taken.emplace_back(r);
  std::vector<std::string> names;  // lower-cased and trimmed; empty where not looked at
  for (const auto& h : header) {
    const bool free = std::find(taken.begin(), taken.end(), h) == taken.end();
    names.push_back(free && h.size() <= kMaxRecognisedName ? lower(trim(h)) : std::string());
  }
  std::vector<RecognisedColumn> found;
  const auto take = [&](std::string_view role, const auto& fits) {
    if (!wanted(role)) return;
    std::optional<std::size_t> hit;
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (names[i].empty() || !fits(names[i])) continue;
      if (hit) return;  // two candidates: not recognised
      hit = i;
    }
    if (hit) found.push_back({std::string(role), header[*hit]});
  };
  for (const auto& sensor : kSensors)
    for (int axis = 0; axis < 3; ++axis)
      take(sensor.roles[axis], [&](std::string_view n) { return sensor_axis(n, sensor, "xyz"[axis]); });
  take("t_s", time_in_seconds);
  const auto rank = [&](const RecognisedColumn& c) {
    return std::find(roles.begin(), roles.end(), c.role) - roles.begin();
  };
  std::sort(found.begin(), found.end(), [&](const auto& x, const auto& y) { return rank(x) < rank(y); });
  return found;
}

std::optional<std::string> rate_unit_in_name(std::string_view header) {
  const std::string h = lower(header);
  for (const char* deg : {"deg/s", "deg / s", "deg_s", "dps", "\xc2\xb0/s"})
    if (h.find(deg) != std::string::npos) return "deg/s";
  for (const char* rad : {"rad/s", "rad / s", "rad_s", "radps"})
    if (h.find(rad) != std::string::npos) return "rad/s";
  return std::nullopt;
}

}  // namespace maghead
