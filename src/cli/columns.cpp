#include "columns.hpp"

#include "maghead/error.hpp"

namespace maghead::cli {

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

std::optional<std::size_t> find_column(const CsvReader& csv, const ColumnMap& map, std::string_view canonical) {
  const auto it = map.find(canonical);
  return csv.find(it == map.end() ? canonical : std::string_view(it->second));
}

std::size_t require_column(const CsvReader& csv, const ColumnMap& map, std::string_view canonical) {
  const auto it = map.find(canonical);
  if (it == map.end()) return csv.require(canonical);
  if (auto i = csv.find(it->second)) return *i;
  std::string has;
  for (const auto& h : csv.header()) has += (has.empty() ? "" : ", ") + h;
  throw InputError(csv.source() + ": missing column '" + it->second + "' (mapped to '" + std::string(canonical) +
                   "' by --columns; the header has: " + has + ")");
}

}  // namespace maghead::cli
