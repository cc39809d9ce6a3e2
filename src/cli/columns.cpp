#include "columns.hpp"

#include "maghead/error.hpp"

namespace maghead::cli {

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
