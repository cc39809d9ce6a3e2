#pragma once
// Internal: `--columns canonical=Header Name,...` mapping of CSV column names, shared by the subcommands that read
// CSV files (calibrate, heading, field --input).
#include <map>
#include <optional>
#include <string>
#include <string_view>

#include "maghead/csv.hpp"

namespace maghead::cli {

/// canonical name -> header name in the file.
using ColumnMap = std::map<std::string, std::string, std::less<>>;

/// Parses "mx=Magnetometer X (uT),my=Magnetometer Y (uT)". Throws InputError ("--columns: ...") for an entry
/// without '=', an empty side, or a canonical name given twice.
ColumnMap parse_column_map(std::string_view spec);

/// Index of the column that plays `canonical` (its mapped header name, or the canonical name itself).
std::optional<std::size_t> find_column(const CsvReader& csv, const ColumnMap& map, std::string_view canonical);
/// Same, required: throws InputError naming the file and the missing column (and its mapping, if any).
std::size_t require_column(const CsvReader& csv, const ColumnMap& map, std::string_view canonical);

}  // namespace maghead::cli
