// Checks shared by the command-line fuzz targets.
#pragma once

#include <cctype>
#include <cstddef>
#include <string>
#include <vector>

namespace maghead::fuzz {

// True when `text` holds a non-finite number as a token of its own (nan, -nan, inf, -inf, infinity, any case),
// delimited as a CSV, JSON or table field: issue 15 requires that no result is ever printed that way. Tokens that
// an argument spells itself (echoed back in a message or a pass-through name) are not results and are skipped.
inline bool prints_non_finite(const std::string& text, const std::vector<std::string>& args) {
  auto delim = [](char c) {
    return c == ',' || c == ' ' || c == '\n' || c == '\t' || c == ':' || c == '[' || c == ']' || c == '"';
  };
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && delim(text[i])) ++i;
    std::size_t j = i;
    while (j < text.size() && !delim(text[j])) ++j;
    std::string tok = text.substr(i, j - i);
    for (char& c : tok) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (!tok.empty() && (tok[0] == '-' || tok[0] == '+')) tok.erase(0, 1);
    if (tok == "nan" || tok == "inf" || tok == "infinity") {
      bool echoed = false;
      for (const auto& a : args) {
        std::string l = a;
        for (char& c : l) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        if (l.find(tok) != std::string::npos) echoed = true;
      }
      if (!echoed) return true;
    }
    i = j;
  }
  return false;
}

}  // namespace maghead::fuzz
