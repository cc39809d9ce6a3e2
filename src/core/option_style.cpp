// Option spellings of the two front ends (option_style.hpp).
#include "maghead/option_style.hpp"

#include <algorithm>

namespace maghead {

std::string option_name(OptionStyle style, std::string_view name) {
  std::string s(name);
  if (style == OptionStyle::cli) {
    std::replace(s.begin(), s.end(), '_', '-');
    s.insert(0, "--");
  }
  return s;
}

std::string option_text(OptionStyle style, std::string_view name, std::string_view value) {
  if (style == OptionStyle::cli) return option_name(style, name) + " " + std::string(value);
  return std::string(name) + "='" + std::string(value) + "'";
}

}  // namespace maghead
