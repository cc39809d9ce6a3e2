#include "maghead/csv.hpp"

#include <fast_float/fast_float.h>

#include <cmath>
#include <cstdint>
#include <set>

#include "maghead/error.hpp"

namespace maghead {

namespace {
std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}
bool is_blank(std::string_view s) { return trim(s).empty(); }
}  // namespace

NumberStatus parse_number(std::string_view text, double& out) noexcept {
  text = trim(text);
  if (text.empty()) return NumberStatus::empty;
  const char* first = text.data();
  const char* last = text.data() + text.size();
  if (*first == '+') ++first;  // fast_float rejects a leading '+'
  if (first == last) return NumberStatus::invalid;
  // Fast path for what loggers write, -?d+(.d+)? with at most 15 digits: the digits as an exact integer (< 2^53)
  // divided by an exact power of ten is one correctly rounded operation, the same double as fast_float's.
  {
    static constexpr double kPow10[] = {1e0, 1e1, 1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                        1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15};
    const char* p = first;
    const bool negative = *p == '-';
    p += negative;
    std::uint64_t mantissa = 0;
    int digits = 0, fraction = 0;
    for (; p < last && static_cast<unsigned>(*p - '0') < 10u && digits < 16; ++p, ++digits)
      mantissa = mantissa * 10 + static_cast<unsigned>(*p - '0');
    if (digits > 0 && p + 1 < last && *p == '.') {
      ++p;
      for (; p < last && static_cast<unsigned>(*p - '0') < 10u && digits < 16; ++p, ++digits, ++fraction)
        mantissa = mantissa * 10 + static_cast<unsigned>(*p - '0');
    }
    if (p == last && digits > 0 && digits <= 15 && (fraction > 0 || last[-1] != '.')) {
      const double v = static_cast<double>(mantissa) / kPow10[fraction];
      out = negative ? -v : v;
      return NumberStatus::ok;
    }
  }
  const auto res = fast_float::from_chars(first, last, out);
  if (res.ptr != last) return NumberStatus::invalid;
  if (res.ec == std::errc::result_out_of_range) {
    // Overflow is not finite; underflow to 0 or a subnormal is a fine number.
    if (std::isinf(out) || std::abs(out) > 1.0) return NumberStatus::not_finite;
    return NumberStatus::ok;
  }
  if (res.ec != std::errc()) return NumberStatus::invalid;
  if (!std::isfinite(out)) return NumberStatus::not_finite;
  return NumberStatus::ok;
}

const char* describe(NumberStatus s) noexcept {
  switch (s) {
    case NumberStatus::ok:
      return "ok";
    case NumberStatus::empty:
      return "empty field";
    case NumberStatus::not_finite:
      return "not a finite number";
    case NumberStatus::invalid:
      return "not a number";
  }
  return "not a number";
}

bool split_csv_line(std::string_view line, std::vector<std::string_view>& fields, std::string& storage) {
  fields.clear();
  storage.clear();
  // Reserve so that views into storage stay valid while it grows.
  if (line.find('"') != std::string_view::npos) storage.reserve(line.size());
  std::size_t i = 0;
  const std::size_t n = line.size();
  while (true) {
    // Leading spaces before a quote are allowed.
    std::size_t j = i;
    while (j < n && (line[j] == ' ' || line[j] == '\t')) ++j;
    if (j < n && line[j] == '"') {
      const std::size_t start = storage.size();
      std::size_t k = j + 1;
      bool closed = false;
      while (k < n) {
        if (line[k] == '"') {
          if (k + 1 < n && line[k + 1] == '"') {
            storage.push_back('"');
            k += 2;
            continue;
          }
          closed = true;
          ++k;
          break;
        }
        storage.push_back(line[k++]);
      }
      if (!closed) return false;
      fields.emplace_back(storage.data() + start, storage.size() - start);
      while (k < n && line[k] != ',') ++k;  // text after the closing quote is ignored
      if (k >= n) return true;
      i = k + 1;
    } else {
      // A byte loop: fields are short, shorter than memchr's set-up pays for.
      std::size_t comma = i;
      while (comma < n && line[comma] != ',') ++comma;
      fields.push_back(line.substr(i, comma - i));
      if (comma == n) return true;
      i = comma + 1;
    }
  }
}

CsvReader::CsvReader(std::istream& in, std::string source) : in_(in), source_(std::move(source)) {
  if (!in_) throw InputError(source_ + ": cannot read");
  // The header is the first non-blank line.
  do {
    if (!read_line()) throw InputError(source_ + ": empty file (expected a header line)");
  } while (is_blank(line_));
  if (line_.size() >= 3 && static_cast<unsigned char>(line_[0]) == 0xEF &&
      static_cast<unsigned char>(line_[1]) == 0xBB && static_cast<unsigned char>(line_[2]) == 0xBF) {
    line_.erase(0, 3);
  }
  if (!split_csv_line(line_, fields_, unquoted_)) throw InputError(where() + "unterminated quote in the header");
  std::set<std::string> seen;
  for (const auto f : fields_) {
    std::string name(trim(f));
    if (name.empty()) throw InputError(where() + "empty column name in the header");
    if (!seen.insert(name).second) throw InputError(where() + "duplicated column '" + name + "' in the header");
    header_.push_back(std::move(name));
  }
  fields_.clear();
}

std::optional<std::size_t> CsvReader::find(std::string_view name) const {
  for (std::size_t i = 0; i < header_.size(); ++i)
    if (header_[i] == name) return i;
  return std::nullopt;
}

std::size_t CsvReader::require(std::string_view name) const {
  if (auto i = find(name)) return *i;
  std::string has;
  for (const auto& h : header_) has += (has.empty() ? "" : ", ") + h;
  throw InputError(source_ + ": missing required column '" + std::string(name) + "' (the header has: " + has + ")");
}

bool CsvReader::read_line() {
  if (!std::getline(in_, line_)) return false;
  ++line_no_;
  if (!line_.empty() && line_.back() == '\r') line_.pop_back();
  return true;
}

bool CsvReader::next() {
  do {
    if (!read_line()) {
      fields_.clear();
      return false;
    }
  } while (is_blank(line_));
  row_error_.clear();
  if (!split_csv_line(line_, fields_, unquoted_)) row_error_ = "unterminated quote";
  return true;
}

std::string CsvReader::where() const { return source_ + ":" + std::to_string(line_no_) + ": "; }

}  // namespace maghead
