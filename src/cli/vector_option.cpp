#include "vector_option.hpp"

#include <fmt/format.h>

#include <string_view>
#include <vector>

#include "maghead/csv.hpp"
#include "maghead/error.hpp"

namespace maghead::cli {

Vec3 parse_vector_option(const std::string& text, const char* option, const char* what) {
  std::vector<std::string_view> parts;
  std::string storage;
  split_csv_line(text, parts, storage);
  if (parts.size() != 3)
    throw InputError(fmt::format("{}: expected {} (three numbers), got '{}'", option, what, excerpt(text)));
  Vec3 v;
  for (int i = 0; i < 3; ++i) {
    const NumberStatus s = parse_number(parts[static_cast<std::size_t>(i)], v(i));
    if (s != NumberStatus::ok) throw InputError(fmt::format("{}: component {}: {}", option, i + 1, describe(s)));
  }
  return v;
}

}  // namespace maghead::cli
