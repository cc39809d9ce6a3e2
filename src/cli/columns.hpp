#pragma once
// Internal: `--columns canonical=Header Name,...` mapping of CSV column names, shared by the subcommands that read
// CSV files (calibrate, heading, field --input).
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "maghead/column_names.hpp"
#include "maghead/csv.hpp"

namespace maghead::cli {

/// Index of the column that plays `canonical` (its mapped header name, or the canonical name itself).
std::optional<std::size_t> find_column(const CsvReader& csv, const ColumnMap& map, std::string_view canonical);
/// Same, required: throws InputError naming the file and the missing column (and its mapping, if any).
std::size_t require_column(const CsvReader& csv, const ColumnMap& map, std::string_view canonical);

}  // namespace maghead::cli
