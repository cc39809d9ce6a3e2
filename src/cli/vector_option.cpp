#include "vector_option.hpp"

#include <fmt/format.h>

#include <string_view>
#include <vector>

#include "maghead/csv.hpp"
#include "maghead/error.hpp"

namespace maghead::cli {

std::vector<double> parse_numbers_option(const std::string& text, const char* option, const char* what,
                                         std::size_t count) {
  std::vector<std::string_view> parts;
  std::string storage;
  split_csv_line(text, parts, storage);
  if (parts.size() != count)
    throw InputError(fmt::format("{}: expected {} ({} numbers), got '{}'", option, what,
                                 count == 2   ? "two"
                                 : count == 3 ? "three"
                                              : std::to_string(count),
                                 excerpt(text)));
  std::vector<double> v(count);
  for (std::size_t i = 0; i < count; ++i) {
    const NumberStatus s = parse_number(parts[i], v[i]);
    if (s != NumberStatus::ok) throw InputError(fmt::format("{}: component {}: {}", option, i + 1, describe(s)));
  }
  return v;
}

Vec3 parse_vector_option(const std::string& text, const char* option, const char* what) {
  const std::vector<double> v = parse_numbers_option(text, option, what, 3);
  return {v[0], v[1], v[2]};
}

}  // namespace maghead::cli
